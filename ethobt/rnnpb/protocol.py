"""The two experimental protocols and imitation through recognition (Sec. III-C, IV of the
RNNPB paper).

* ``ours``: the network trains closed loop (its generated output is its next input), on
  noise-free reference movements.
* ``paper``: BPTT on the demonstrations with the demonstrated joints as input (teacher
  forcing, Sec. III-B); the arm3 demonstrations are recorded on a NAO-like arm with lag
  and sensor noise (:mod:`ethobt.rnnpb.plant`), and the arm3 imitation that is counted
  runs on that arm through eq. (11).

Under both, imitation is scored the paper's way: the PB of each demonstration is
recognised by eq. (10) and the movement is regenerated from it; E_goal and E_shape (eqs.
12-13) of the regenerated movement against the demonstration decide success.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ethobt.rnnpb.metrics import errors
from ethobt.rnnpb.network import Array, Params, Sizes, forward, initial_state
from ethobt.rnnpb.plant import NaoLike, Plant, demonstrate
from ethobt.rnnpb.references import ReferenceSet
from ethobt.rnnpb.training import generate, recognize

PROTOCOLS = ("ours", "paper")
#: Weight a of the sensed joints in eq. (11) (Sec. IV-C: 0.7).
BLEND = 0.7


def check_protocol(protocol: str) -> None:
    """ValueError naming the choices for an unknown protocol."""
    if protocol not in PROTOCOLS:
        raise ValueError(f"unknown protocol {protocol!r}; choose one of {PROTOCOLS}")


def demonstrations(refs: ReferenceSet, protocol: str, nao: NaoLike, seed: int) -> Array:
    """What the network learns from, (S, L, n_io): the references, or under the paper
    protocol the arm3 references as recorded on the NAO-like arm."""
    check_protocol(protocol)
    if protocol == "paper" and refs.robot.name == "arm3":
        return demonstrate(refs.sequences, nao, seed)
    return refs.sequences


def generate_on_arm(
    params: Params,
    sizes: Sizes,
    pb: Array,
    y0: Array,
    length: int,
    nao: NaoLike,
    seeds: Sequence[int],
) -> Array:
    """Eq. (11) with the NAO-like arm in the loop, every network and PB (K, S, P) at once.

    The input of step n is ``a * y_robot + (1 - a) * y_net`` of step n - 1, the network's
    joint output is the arm's next target; network k's sensor noise is drawn from seeds[k].
    Returns the arm's true joints (L, K, S, n_io)."""
    k, n_seq, _ = pb.shape
    io, dtype = sizes.n_io, params.w21.dtype
    state = initial_state(np.asarray(y0, dtype), k, n_seq, sizes, dtype)
    rngs = [np.random.default_rng([int(s), 12]) for s in seeds]
    plant = Plant(nao, np.broadcast_to(y0, (k, n_seq, io)), rngs)
    true = [plant.q.copy()]
    x = np.asarray(pb, dtype)
    for _ in range(length - 1):
        state[..., :io] = BLEND * plant.sense() + (1.0 - BLEND) * state[..., :io]
        state = np.ascontiguousarray(forward(params, sizes, x, state, 2).s[:, 1])
        plant.step(state[..., :io])
        true.append(plant.q.copy())
    return np.stack(true)


@dataclass
class Imitation:
    """Recognised PBs (K, S, P) and the errors (K, S) of the movements regenerated from them."""

    pb: Array
    e_goal: Array
    e_shape: Array


def imitate(
    params: Params,
    sizes: Sizes,
    demos: Array,
    refs: ReferenceSet,
    protocol: str,
    nao: NaoLike,
    seeds: Sequence[int],
    recognize_iterations: int = 300,
    kernel: str = "numpy",
) -> Imitation:
    """Eq. (10) on each demonstration (S, L, n_io), then generation from the recognised PB:
    closed loop, or for arm3 under the paper protocol on the NAO-like arm (eq. 11) with
    network k's sensor noise drawn from seeds[k]."""
    seqs = np.swapaxes(np.asarray(demos, params.w21.dtype), 0, 1)  # (L, S, n_io)
    pb, _ = recognize(params, sizes, seqs, iterations=recognize_iterations, kernel=kernel)
    length = seqs.shape[0]
    if protocol == "paper" and refs.robot.name == "arm3":
        gen = generate_on_arm(params, sizes, pb, seqs[0], length, nao, seeds)
    else:
        gen = generate(params, sizes, pb, seqs[0], length)
    err = errors(seqs, gen, refs.timing)
    return Imitation(pb=pb, e_goal=err.e_goal, e_shape=err.e_shape)
