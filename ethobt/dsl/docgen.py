"""The DSL reference (``docs/dsl-reference.md``), generated from :mod:`ethobt.dsl.spec` and the
registry: every field with its type, default and an example, every world backend's percepts
(with units), starts, parameters and geometry, and the expression functions.

``ethobt reference`` writes it and ``ethobt reference --check`` says whether it is stale (the
CLI, which registers the built-in worlds, calls :func:`reference`; a test runs the check, so
the reference cannot drift from the code).
"""

from __future__ import annotations

import types
from collections.abc import Iterator
from typing import Annotated, Any, Literal, Union, get_args, get_origin

import yaml
from pydantic import BaseModel

from ethobt.dsl import registry, spec
from ethobt.dsl.expr.library import FUNCTION_TABLE

#: One example per mapping of the DSL, as it would appear in a task file.
EXAMPLES: dict[type[BaseModel], str] = {
    spec.WorldSpec: "world: {name: pbig, backend: kinematic, seed: 0, start: right, "
    "max_steps: 500, params: {motion_noise: 0.02}}",
    spec.PrimitiveSpec: "MOVE_FFL: {forward: 40, turn: 5}",
    spec.ExpressionDrive: "energy_need: {value: 1 - battery.level}",
    spec.DynamicDrive: "hunger: {initial: 0.2, growth: 0.01, min: 0, max: 1}",
    spec.RuleSpec: '- {if: "box.bearing > 5", do: MOVE_FL}',
    spec.PolicySpec: 'policy: {state: fig11, table: {"0,1,2,0": MOVE_FFL}, default: TURN_L}',
    spec.RnnpbSpec: "rnnpb: {model: ../demos/arm2_model.npz, pb: [0.838, 0.894], blend: 0.7}",
    spec.RepeatPattern: "search: {repeat: [TURN_L]}",
    spec.RulesPattern: 'steer: {rules: [{if: "box.bearing > 5", do: MOVE_FL}, {do: MOVE_F}]}',
    spec.PolicyPattern: "learned: {policy: {state: fig11, default: MOVE_F}}",
    spec.RnnpbPattern: "reach_b: {rnnpb: {model: ../demos/arm2_model.npz, pb: [0.838, 0.894]}}",
    spec.LearnedProvenance: "learned: {reliability: 0.83, episodes: 12, method: sprl}",
    spec.DbmSpec: "- {name: push, pf: lined_up, ap: push, releaser: near, next: null}",
    spec.SbmLearningSpec: "learn: {pfs: [box_far, lined_up], aps: [search, push], "
    "starts: [left, right]}",
    spec.SbmSpec: "pbig: {drives: [task_urge], perception: [], effect_gain: 0.1, "
    "goal: box_in_goal, explore: search, dbms: [{name: push, pf: lined_up, ap: push}]}",
    spec.StateFeature: "- {name: box_dist, value: box.dist, bins: [0.3, 0.8]}",
    spec.ExplorationSpec: "exploration: {kind: softmax, temperature: 0.1}",
    spec.LearningSpec: "learning: {method: sprl, alpha: 0.8, gamma: 0.8, episodes: 10}",
}


#: Meanings of fields whose spec has no ``description`` (a test checks that every field has one).
FIELD_NOTES: dict[str, str] = {
    "Task.$schema": "JSON Schema for editors (the first-line comment does the same)",
    "Task.ethobt": "DSL version",
    "Task.name": "the task's name",
    "Task.description": "free text",
    "Task.world": "the world the task runs in, and its defaults",
    "Task.primitives": "primitive actions by name; default: the ten of Table 2",
    "Task.releasers": "releasers (eq. (2)) other than a DBM's own perception filter",
    "Task.internal_states": "drives, V_IS of eq. (5)",
    "Task.state_encoders": "discretisers of percepts for `policy` patterns and learning",
    "Task.action_patterns": "action patterns by name: one primitive (or joint targets) a tick",
    "Task.sbms": "static behavioural motivations, one per task (eq. (5))",
    "Task.learning": "settings of SPRL and the baselines",
    "WorldSpec.name": "a label for the world",
    "WorldSpec.seed": "world seed (`run --seed` overrides it)",
    "WorldSpec.start": "named start configuration (`run --start` overrides it)",
    "WorldSpec.max_steps": "primitives before a run stops (`run --max-steps` overrides it)",
    "ExpressionDrive.value": "its value, an expression over percepts or a constant",
    "DynamicDrive.initial": "level at the start of a run",
    "DynamicDrive.min": "lowest level",
    "DynamicDrive.max": "highest level",
    "RuleSpec.if": "condition; the rule applies when it is positive (no `if`: always)",
    "RuleSpec.do": "the primitive",
    "PolicySpec.table": "encoded state (`i,j,...` bin indices) -> primitive",
    "RnnpbSpec.model": "network file (.npz of `ethobt imitate train`), relative to the task",
    "RnnpbSpec.pb": "parametric bias values in (0, 1), one per PB unit",
    "RnnpbSpec.demo": "demonstration CSV: its PB is recognised when the task loads (eq. (10))",
    "RulesPattern.rules": "the rules, first match wins",
    "PolicyPattern.policy": "the state encoder and table",
    "RnnpbPattern.rnnpb": "the network and its PB",
    "LearnedProvenance.reliability": "v_LTM of the learned transition (Fig. 8)",
    "LearnedProvenance.episodes": "learning episodes it took",
    "LearnedProvenance.method": "sprl, q or dyna",
    "DbmSpec.name": "the DBM's name, unique in its SBM",
    "DbmSpec.pf": "its perception filter (V_PF of eq. (1))",
    "DbmSpec.ap": "the action pattern it runs when selected",
    "DbmSpec.learned": "provenance, when learning inserted it",
    "SbmSpec.effect_gain": "effect_DBM = effect_gain * max V_DBM in eq. (5)",
    "SbmSpec.dbms": "the DBMs, from the first behaviour to the goal",
    "StateFeature.name": "feature name",
    "StateFeature.value": "the expression that is binned",
    "ExplorationSpec.kind": "softmax or epsilon-greedy",
    "ExplorationSpec.temperature": "softmax temperature",
    "ExplorationSpec.epsilon": "probability of a random action (epsilon-greedy)",
    "LearningSpec.method": "sprl (Fig. 6), q (Q-learning) or dyna (Dyna-Q)",
    "LearningSpec.alpha": "learning rate",
    "LearningSpec.gamma": "discount",
    "LearningSpec.eta": "rate of the LTM reliability update (Fig. 6)",
    "LearningSpec.episodes": "learning episodes (`learn --episodes` overrides it)",
    "LearningSpec.exploration": "how the learner explores",
}


def meaning(model: type[BaseModel], key: str) -> str:
    """A field's meaning: its description in the spec, else its note here."""
    field = next(f for n, f in model.model_fields.items() if (f.alias or n) == key)
    return field.description or FIELD_NOTES.get(f"{model.__name__}.{key}", "")


def example_value(model: type[BaseModel]) -> Any:
    """A model's example as plain data: a list item is taken out of its list, and an entry
    ``name: {...}`` whose key is not a field of the model gives its value."""
    value = yaml.safe_load(EXAMPLES[model])
    if isinstance(value, list):
        value = value[0]
    keys = set(value)
    fields = {f.alias or n for n, f in model.model_fields.items()}
    return value[keys.pop()] if len(keys) == 1 and not keys & fields else value


def type_name(annotation: Any) -> str:
    """A reader's name for a field type: ``list of name``, ``mapping name -> number``..."""
    origin, args = get_origin(annotation), get_args(annotation)
    if origin is Annotated:
        if annotation is spec.Name or args[0] is str and "pattern" in repr(args[1:]):
            return "name"
        if annotation == spec.Expr:
            return "expression"
        if annotation == spec.ActionPatternSpec:
            return "action pattern"
        return type_name(args[0])
    if origin in (Union, types.UnionType):
        named = [type_name(a) for a in args if a is not type(None)]
        return " \\| ".join(named) + (" \\| null" if type(None) in args else "")
    if origin is Literal:
        return " \\| ".join(f"`{a}`" for a in args)
    if origin is list:
        return f"list of {type_name(args[0])}"
    if origin is dict:
        return f"mapping {type_name(args[0])} → {type_name(args[1])}"
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return f"[{annotation.__name__}](#{annotation.__name__.lower()})"
    simple = {bool: "boolean", int: "integer", float: "number", str: "string"}
    return simple.get(annotation, str(annotation))


def _default(field: Any) -> str:
    if field.is_required():
        return "**required**"
    if field.default_factory is not None:
        made = field.default_factory()
        if field.default_factory is spec._table2:
            return "Table 2"
        return "its defaults" if isinstance(made, BaseModel) else f"`{made!r}`"
    if isinstance(field.default, BaseModel):
        return "its defaults"
    return "null" if field.default is None else f"`{field.default!r}`"


def field_type(field: Any) -> str:
    """The type of a field; pydantic keeps a top-level Annotated's extras in ``metadata``."""
    extras = repr(field.metadata)
    if "_check_expression" in extras:
        return "expression" + (" \\| null" if "None" in repr(field.annotation) else "")
    if "pattern=" in extras and field.annotation in (str, str | None):
        return "name" + (" \\| null" if field.annotation is not str else "")
    return type_name(field.annotation) + _bounds(field.metadata)


#: annotated-types constraints pydantic keeps in a field's metadata -> how they read.
_BOUNDS = (("ge", "≥"), ("gt", ">"), ("le", "≤"), ("lt", "<"), ("min_length", "length ≥"))


def _bounds(metadata: list[Any]) -> str:
    shown = [
        f"{sign} {getattr(m, attr)}" for m in metadata for attr, sign in _BOUNDS if hasattr(m, attr)
    ]
    return f", {', '.join(shown)}" if shown else ""


def fields_table(model: type[BaseModel]) -> Iterator[str]:
    yield "| key | type | default | meaning |"
    yield "|---|---|---|---|"
    for name, field in model.model_fields.items():
        key = field.alias or name
        note = meaning(model, key).replace("|", "\\|")
        yield f"| `{key}` | {field_type(field)} | {_default(field)} | {note} |"


def model_section(model: type[BaseModel], level: str = "###") -> Iterator[str]:
    yield f"{level} {model.__name__}"
    yield ""
    yield (model.__doc__ or "").strip().split("\n\n")[0].replace("\n", " ")
    yield ""
    yield from fields_table(model)
    if model in EXAMPLES:
        yield ""
        yield f"Example: `{EXAMPLES[model]}`"
    yield ""


def world_section(kind: registry.WorldKind) -> Iterator[str]:
    yield f"### `{kind.name}`"
    yield ""
    joints = f" Joints: {kind.joints} (`rnnpb` action patterns)." if kind.joints else ""
    yield f"{kind.summary}.{joints}"
    yield ""
    yield "| percept | unit | meaning |"
    yield "|---|---|---|"
    yield from (f"| `{p.name}` | {p.unit} | {p.meaning} |" for p in kind.percepts)
    yield ""
    if kind.starts:
        yield "| start | what it is |"
        yield "|---|---|"
        for name, what in kind.starts.items():
            default = " (default)" if name == kind.default_start else ""
            yield f"| `{name}`{default} | {what} |"
        yield ""
    yield f"Parameters (`world.params`, {kind.params.__name__}):"
    yield ""
    yield from fields_table(kind.params)
    yield ""
    if kind.geometry:
        yield "Geometry: " + "; ".join(f"{k} {v}" for k, v in kind.geometry.items()) + "."
        yield ""


def reference() -> str:
    """The whole reference, as Markdown."""
    lines = [
        "# DSL reference",
        "",
        "<!-- Generated by `ethobt reference` (ethobt/dsl/docgen.py) from ethobt/dsl/spec.py and"
        " the",
        "     registry; do not edit by hand (tests/test_docs.py checks it). -->",
        "",
        "The semantics (eqs. (1)-(5), DBM order, exploit/explore) are in `docs/dsl.md`; a first",
        "task step by step is `docs/tutorial.md`. Supported DSL versions (`ethobt:`): "
        + ", ".join(map(str, spec.DSL_VERSIONS))
        + ".",
        "",
        "## The task file",
        "",
        *model_section(spec.Task, "###"),
        "## Mappings",
        "",
    ]
    for model in (
        spec.WorldSpec,
        spec.PrimitiveSpec,
        spec.ExpressionDrive,
        spec.DynamicDrive,
        spec.StateFeature,
        spec.SbmSpec,
        spec.DbmSpec,
        spec.SbmLearningSpec,
        spec.LearnedProvenance,
        spec.LearningSpec,
        spec.ExplorationSpec,
    ):
        lines += model_section(model)
    lines += ["## Action-pattern kinds", ""]
    lines.append("An action pattern has exactly one kind key, and may have `reduces` (a mapping")
    lines.append("internal state → amount per step: a consummatory pattern).")
    lines.append("")
    for kind in registry.patterns().values():
        lines += [f"### `{kind.name}`: {kind.summary}", ""]
        lines += model_section(kind.model, "####")
    lines += [*model_section(spec.RuleSpec), *model_section(spec.PolicySpec)]
    lines += model_section(spec.RnnpbSpec)
    lines += ["## World backends", ""]
    lines.append("A perception filter reads only the percepts of the task's world; `validate`")
    lines.append("checks each name (and `--world` another backend). Bearings are degrees,")
    lines.append("positive to the left; distances metres; flags count as 1/0.")
    lines.append("")
    for world in registry.worlds().values():
        lines += world_section(world)
    lines += ["## Expressions", ""]
    lines.append("Numbers, `true`/`false`, dotted percept names, `and` (min), `or` (max), `not`,")
    lines.append("comparisons (chains too), `+ - * /`, unary `-`, `x if c else y`, and:")
    lines.append("")
    lines += ["| function | gives |", "|---|---|"]
    lines += [f"| `{name}` | {row[3]} |" for name, row in FUNCTION_TABLE.items()]
    lines.append("")
    return "\n".join(lines)
