"""Learning of action patterns and DBM sequences: SPRL (Fig. 6), Q-learning, Dyna-Q, Fig. 8."""

from __future__ import annotations

from ethobt.learning.episodes import Episode
from ethobt.learning.insert import LearnedNode, grow_in_tree
from ethobt.learning.ltm import GOAL, LongTermMemory
from ethobt.learning.qlearning import DynaQ, QLearning
from ethobt.learning.results import Comparison, LearnRun, compare
from ethobt.learning.runner import METHODS, Protocol, learn_ap, learn_sbm
from ethobt.learning.saved import ltm_path, save
from ethobt.learning.sprl import Sprl
from ethobt.learning.together import learn_sbms

__all__ = [
    "GOAL",
    "METHODS",
    "Comparison",
    "DynaQ",
    "Episode",
    "LearnRun",
    "LearnedNode",
    "LongTermMemory",
    "Protocol",
    "QLearning",
    "Sprl",
    "compare",
    "grow_in_tree",
    "learn_ap",
    "learn_sbm",
    "learn_sbms",
    "ltm_path",
    "save",
]
