"""The DSL reference (``docs/dsl-reference.md``), generated from :mod:`ethobt.dsl.spec` and the
registry: every field with its type, default and an example, every world backend's percepts
(with units), starts, parameters and geometry, and the expression functions.

``ethobt reference`` writes it and ``ethobt reference --check`` says whether it is stale (the
CLI, which registers the built-in worlds, calls :func:`reference`; a test runs the check, so
the reference cannot drift from the code).
"""

from __future__ import annotations

import types
from collections.abc import Iterable, Iterator
from typing import Annotated, Any, Literal, Union, get_args, get_origin

import yaml
from pydantic import BaseModel
from pydantic.fields import FieldInfo

from ethobt.dsl import registry, schema, spec
from ethobt.dsl.expr.library import FUNCTION_TABLE
from ethobt.dsl.world import TABLE2_PRIMITIVES

#: One example per mapping of the DSL, as it would appear in a task file (a pattern kind
#: declares its own: :attr:`ethobt.dsl.registry.PatternKind.examples`).
EXAMPLES: dict[type[BaseModel], str] = {
    spec.WorldSpec: "world: {name: pbig, backend: kinematic, seed: 0, start: right, "
    "max_steps: 500, params: {motion_noise: 0.02}}",
    spec.PrimitiveSpec: "MOVE_FFL: {forward: 40, turn: 5}",
    spec.ExpressionDrive: "energy_need: {value: 1 - energy.level}",
    spec.DynamicDrive: "hunger: {initial: 0.2, growth: 0.01, min: 0, max: 1}",
    spec.LearnedProvenance: "learned: {reliability: 0.83, episodes: 12, method: sprl}",
    spec.DbmSpec: "- {name: push, pf: lined_up, ap: push, releaser: near, next: null}",
    spec.SbmLearningSpec: "learn: {pfs: [box_far, lined_up], aps: [search, push], "
    "starts: [left, right]}",
    spec.SbmSpec: "pbig: {drives: [task_urge], perception: [], effect_gain: 0.1, "
    "goal: box_in_goal, explore: search, dbms: [{name: push, pf: lined_up, ap: push}]}",
    spec.StateFeature: "- {name: target_dist, value: target.dist, bins: [0.3, 0.8]}",
    spec.ExplorationSpec: "exploration: {kind: softmax, temperature: 0.1}",
    spec.LearningSpec: "learning: {method: sprl, alpha: 0.8, gamma: 0.8, episodes: 10}",
}


#: Meanings of fields of spec.py whose spec has no ``description`` (a pattern kind declares its
#: own: :attr:`ethobt.dsl.registry.PatternKind.notes`; a test checks that every field has one).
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
    "LearnedProvenance.reliability": "v_LTM of the learned transition (Fig. 8)",
    "LearnedProvenance.episodes": "learning episodes it took",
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
    "LearningSpec.alpha": "learning rate",
    "LearningSpec.gamma": "discount",
    "LearningSpec.eta": "rate of the LTM reliability update (Fig. 6)",
    "LearningSpec.episodes": "learning episodes (`learn --episodes` overrides it)",
    "LearningSpec.exploration": "how the learner explores",
}


def _methods(cited: bool) -> str:
    """``sprl (Fig. 6), q (Q-learning) or dyna (Dyna-Q)``: the learning methods' names."""
    kinds = registry.learners(plugins=False).values()
    named = [f"{k.name} ({k.summary})" if cited else k.name for k in kinds]
    return " or ".join([", ".join(named[:-1]), named[-1]] if len(named) > 1 else named)


def _pattern_kinds() -> Iterable[registry.PatternKind[Any]]:
    """The built-in pattern kinds, and the plug-ins' that are loaded (``reference(plugins=True)``
    loads them): a broken plug-in does not stop the built-in reference."""
    registry.patterns(plugins=False)
    return registry.PATTERNS.loaded().values()


def notes() -> dict[str, str]:
    """Every field note: spec.py's, the learning methods', and each pattern kind's."""
    found = {
        **FIELD_NOTES,
        "LearnedProvenance.method": _methods(cited=False),
        "LearningSpec.method": _methods(cited=True),
    }
    for kind in _pattern_kinds():
        found.update(kind.notes)
    return found


def examples() -> dict[type[BaseModel], str]:
    """Every example: spec.py's and each pattern kind's."""
    found = dict(EXAMPLES)
    for kind in _pattern_kinds():
        found.update(kind.examples)
    return found


def _example(model: type[BaseModel]) -> str | None:
    """A model's example; a model narrowed for the schema (schema.schema_models) has its base's."""
    known = examples()
    return known.get(model) or known.get(model.__base__)  # type: ignore[arg-type]


def meaning(model: type[BaseModel], key: str) -> str:
    """A field's meaning: its description in the spec, else its note."""
    field = next(f for n, f in model.model_fields.items() if (f.alias or n) == key)
    return field.description or notes().get(f"{model.__name__}.{key}", "")


def example_value(model: type[BaseModel]) -> object:
    """A model's example as plain data: a list item is taken out of its list, and an entry
    ``name: {...}`` whose key is not a field of the model gives its value."""
    value = yaml.safe_load(examples()[model])
    if isinstance(value, list):
        value = value[0]
    keys = set(value)
    fields = {f.alias or n for n, f in model.model_fields.items()}
    return value[keys.pop()] if len(keys) == 1 and not keys & fields else value


def type_name(annotation: object) -> str:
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
    simple: dict[object, str] = {bool: "boolean", int: "integer", float: "number", str: "string"}
    return simple.get(annotation, str(annotation))


def _default(field: FieldInfo) -> str:
    if field.is_required():
        return "**required**"
    if field.default_factory is not None:
        made = field.get_default(call_default_factory=True)
        if field.default_factory is spec._table2:
            return "Table 2"
        return "its defaults" if isinstance(made, BaseModel) else f"`{made!r}`"
    if isinstance(field.default, BaseModel):
        return "its defaults"
    return "null" if field.default is None else f"`{field.default!r}`"


def field_type(field: FieldInfo) -> str:
    """The type of a field; pydantic keeps a top-level Annotated's extras in ``metadata``."""
    extras = repr(field.metadata)
    if "_check_expression" in extras:
        return "expression" + (" \\| null" if "None" in repr(field.annotation) else "")
    if "pattern=" in extras and field.annotation in (str, str | None):
        return "name" + (" \\| null" if field.annotation is not str else "")
    return type_name(field.annotation) + _bounds(field.metadata)


#: annotated-types constraints pydantic keeps in a field's metadata -> how they read.
_BOUNDS = (("ge", "≥"), ("gt", ">"), ("le", "≤"), ("lt", "<"), ("min_length", "length ≥"))


def _bounds(metadata: list[object]) -> str:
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
    example = _example(model)
    if example is not None:
        yield ""
        yield f"Example: `{example}`"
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
    yield from _primitives(kind)
    yield f"Parameters (`world.params`, {kind.params.__name__}):"
    yield ""
    yield from fields_table(kind.params)
    yield ""
    if kind.terminals:
        ends = [f"`{t.percept}` ({'success' if t.success else 'failure'}, reason `{t.reason}`)"
                for t in kind.terminals]  # fmt: skip
        yield "An episode ends when true: " + "; ".join(ends) + "."
        yield ""
    if kind.geometry:
        yield "Geometry: " + "; ".join(f"{k} {v}" for k, v in kind.geometry.items()) + "."
        yield ""


def _primitives(kind: registry.WorldKind) -> Iterator[str]:
    """The primitives a world kind is driven by, and what a primitive does there."""
    if kind.primitives:
        yield "Primitives it is driven by (a task's `primitives`; their default is Table 2 of the"
        yield "ASM paper whatever the world):"
        yield ""
        yield "| primitive | forward (mm) | turn (deg) |"
        yield "|---|---|---|"
        yield from (f"| `{n}` | {p.forward:g} | {p.turn:g} |" for n, p in kind.primitives.items())
        yield ""
    if not kind.moves:
        yield "A primitive only holds still here: `validate` refuses one that an action pattern"
        yield "of the task would send with a `forward` or `turn` other than 0."
        yield ""


def _default_primitives() -> Iterator[str]:
    """The ten primitives every task has unless it sets ``primitives_replace_defaults``."""
    yield "The defaults, Table 2 of the ASM paper: a task's `primitives` adds to these (a name"
    yield "given again overrides it); `primitives_replace_defaults: true` drops them."
    yield ""
    yield "| primitive | forward (mm) | turn (deg) |"
    yield "|---|---|---|"
    yield from (f"| `{n}` | {p.forward:g} | {p.turn:g} |" for n, p in TABLE2_PRIMITIVES.items())
    yield ""


def nested_models(model: type[BaseModel]) -> Iterator[type[BaseModel]]:
    """The models a model's fields hold, at any depth, in field order (each once)."""
    seen: set[type[BaseModel]] = set()

    def walk(annotation: object) -> Iterator[type[BaseModel]]:
        if isinstance(annotation, type) and issubclass(annotation, BaseModel):
            if annotation not in seen:
                seen.add(annotation)
                yield annotation
                for field in annotation.model_fields.values():
                    yield from walk(field.annotation)
        else:
            for arg in get_args(annotation):
                yield from walk(arg)

    for field in model.model_fields.values():
        yield from walk(field.annotation)


def reference(plugins: bool = False) -> str:
    """The whole reference, as Markdown: ethobt's own kinds (``plugins``: the installed
    plug-ins' too)."""
    _, learning = schema.schema_models(plugins)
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
        learning,
        spec.ExplorationSpec,
    ):
        lines += model_section(model)
        if model is spec.PrimitiveSpec:
            lines += _default_primitives()
    lines += ["## Action-pattern kinds", ""]
    lines.append("An action pattern has exactly one kind key, and may have `reduces` (a mapping")
    lines.append("internal state → amount per step: a consummatory pattern).")
    lines.append("")
    kinds = registry.patterns(plugins).values()
    for kind in kinds:
        lines += [f"### `{kind.name}`: {kind.summary}", ""]
        lines += model_section(kind.model, "####")
    nested = [m for kind in kinds for m in nested_models(kind.model)]
    for shown in dict.fromkeys(nested):  # a model two kinds share, once
        lines += model_section(shown)
    lines += ["## World backends", ""]
    lines.append("A perception filter reads only the percepts of the task's world; `validate`")
    lines.append("checks each name (and `--world` another backend). Bearings are degrees,")
    lines.append("positive to the left; distances metres; flags count as 1/0.")
    lines.append("")
    for world in registry.worlds(plugins).values():
        lines += world_section(world)
    lines += ["## Observers", ""]
    lines.append("What `ethobt run` attaches to the tick loop: `--observe NAME[=ARG]` (repeatable)")
    lines.append("or the observer's own option. Observers only watch: the run is the same.")
    lines.append("")
    lines += ["| observer | option | ARG | what it records |", "|---|---|---|---|"]
    for seen in registry.observers(plugins).values():
        option = f"`{seen.option}`" if seen.option else "-"
        lines.append(f"| `{seen.name}` | {option} | {seen.arg or '-'} | {seen.summary} |")
    lines.append("")
    lines += ["## Expressions", ""]
    lines.append("Numbers, `true`/`false`, dotted percept names, `and` (min), `or` (max), `not`,")
    lines.append("comparisons (chains too), `+ - * /`, unary `-`, `x if c else y`, and:")
    lines.append("")
    lines += ["| function | gives |", "|---|---|"]
    lines += [f"| `{name}` | {row[3]} |" for name, row in FUNCTION_TABLE.items()]
    lines.append("")
    return "\n".join(lines)
