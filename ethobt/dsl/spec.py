"""Pydantic models of the task DSL: the single source of truth for the schema.

A task file is validated in two steps: :class:`Task` checks shapes and types
(``extra="forbid"`` everywhere, expressions compiled once to reject unsafe
syntax), then :func:`ethobt.dsl.checks.check_references` checks every name a DBM, SBM,
rule or action pattern uses and the shape of each SBM's DBM in-tree.
"""

from __future__ import annotations

import functools
from typing import Annotated, Any, Literal, cast, get_args

from pydantic import (
    AfterValidator,
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Discriminator,
    Field,
    PlainValidator,
    SerializeAsAny,
    Tag,
    ValidationError,
    ValidatorFunctionWrapHandler,
    field_validator,
    model_validator,
)
from pydantic_core import ErrorDetails, InitErrorDetails, PydanticCustomError
from pydantic_core.core_schema import ErrorType

from ethobt.dsl import registry
from ethobt.dsl.expr.compiler import ExpressionError, compile_expression
from ethobt.dsl.finite import finite_number
from ethobt.dsl.ports import EXPRESSION, Port
from ethobt.dsl.world import TABLE2_PRIMITIVES, Primitive


@functools.lru_cache(maxsize=16384)
def expression_names(source: str | float | bool) -> frozenset[str]:
    """The percept names an expression reads; raises :class:`ExpressionError` if it is not
    one. Cached: validation compiles each expression, and :mod:`ethobt.dsl.checks` needs its
    names again."""
    return compile_expression(source).names


def _check_expression(value: str | float | bool) -> str | float | bool:
    try:
        expression_names(value)
    except ExpressionError as err:
        raise PydanticCustomError(
            "expression", "{message}", {"message": err.message, "offset": err.offset}
        ) from None
    return value


#: An expression over percepts (docs/dsl.md "Expressions"), or a constant.
Expr = Annotated[
    bool | float | str,
    BeforeValidator(finite_number),
    AfterValidator(_check_expression),
    Field(json_schema_extra={"description": "safe expression over percept names"}),
    EXPRESSION,
]
#: The task-file versions this ethobt reads (the ``ethobt:`` key).
DSL_VERSIONS = (1,)
Name = Annotated[str, Field(pattern=r"^[A-Za-z_][A-Za-z0-9_]*$", max_length=100)]
#: Reference ports (:mod:`ethobt.dsl.ports`): a name of one of the task's tables.
PrimitiveName = Annotated[Name, Port("primitive")]
FilterName = Annotated[Name, Port("perception filter")]
EncoderName = Annotated[Name, Port("state encoder")]
DriveName = Annotated[Name, Port("internal state")]
PatternName = Annotated[Name, Port("action pattern")]


_BUILTIN_ERRORS = frozenset(get_args(ErrorType))


def _detail(err: ErrorDetails) -> InitErrorDetails:
    """An error of a failed validation, ready to be raised again."""
    ctx = err.get("ctx") or {}
    if err["type"] in _BUILTIN_ERRORS:
        return InitErrorDetails(type=err["type"], loc=err["loc"], input=err["input"], ctx=ctx)
    kind = PydanticCustomError(err["type"], "{message}", {**ctx, "message": err["msg"]})
    return InitErrorDetails(type=kind, loc=err["loc"], input=err["input"])


class Strict(BaseModel):
    """A mapping of the DSL: unknown keys are errors that list the allowed keys, and so are NaN
    and infinity in every number."""

    model_config = ConfigDict(extra="forbid", populate_by_name=True, allow_inf_nan=False)

    @model_validator(mode="wrap")
    @classmethod
    def _known_keys(cls, data: Any, handler: ValidatorFunctionWrapHandler) -> Any:
        try:
            return handler(data)
        except ValidationError as error:
            errors = error.errors()
            if not any(e["type"] == "extra_forbidden" and len(e["loc"]) == 1 for e in errors):
                raise
            allowed = [f.alias or n for n, f in cls.model_fields.items()]
            details = []
            for err in errors:
                if err["type"] == "extra_forbidden" and len(err["loc"]) == 1:
                    message = registry.unknown("key", str(err["loc"][0]), allowed)
                    message = message.replace("(known:", "(allowed:", 1)
                    kind = PydanticCustomError("unknown_key", "{message}", {"message": message})
                    details.append(InitErrorDetails(type=kind, loc=err["loc"], input=err["input"]))
                else:
                    details.append(_detail(err))
            raise ValidationError.from_exception_data(error.title, details) from None


def _known_backend(name: str) -> str:
    if name not in registry.worlds():
        message = registry.unknown("world backend", name, registry.worlds())
        raise PydanticCustomError("world_backend", "{message}", {"message": message})
    return name


class WorldSpec(Strict):
    """Which simulated (or real) world runs the task, and its defaults."""

    name: Name = "pbig"
    backend: Annotated[str, AfterValidator(_known_backend)] = Field(
        "kinematic", description="a registered world backend (ethobt.dsl.registry)"
    )
    seed: int = 0
    start: Name | None = None
    max_steps: int = Field(500, ge=1, le=1_000_000)
    params: dict[Name, Annotated[float | bool | str, BeforeValidator(finite_number)]] = Field(
        default_factory=dict,
        description="the backend's keyword arguments; their names, types and ranges are the "
        "backend's declaration (ethobt.dsl.registry.WorldKind.params), checked against it",
    )


class PrimitiveSpec(Strict):
    """A primitive action (Table 2 of the ASM paper)."""

    forward: float = Field(description="forward movement in millimetres")
    turn: float = Field(description="heading change in degrees, positive to the left")


def _table2() -> dict[str, PrimitiveSpec]:
    return {k: PrimitiveSpec(forward=p.forward, turn=p.turn) for k, p in TABLE2_PRIMITIVES.items()}


class ExpressionDrive(Strict):
    """An internal state read from percepts or a constant (V_IS of eq. (5))."""

    value: Expr


class DynamicDrive(Strict):
    """A Hull-style drive: grows every tick, reduced by consummatory action patterns."""

    initial: float = 0.0
    growth: float = Field(0.0, description="added every tick")
    min: float = 0.0
    max: float = 1.0

    @model_validator(mode="after")
    def _bounds(self) -> DynamicDrive:
        if self.min > self.max:
            raise ValueError("min must not exceed max")
        return self


InternalStateSpec = Annotated[
    Annotated[ExpressionDrive, Tag("value")] | Annotated[DynamicDrive, Tag("dynamic")],
    Discriminator(
        lambda v: (
            "value"
            if isinstance(v, ExpressionDrive | dict) and (not isinstance(v, dict) or "value" in v)
            else "dynamic"
        )
    ),
]


class PatternSpec(Strict):
    """What every action-pattern kind accepts besides its own key (the base of kind models)."""

    reduces: dict[Name, float] = Field(
        default_factory=dict, description="internal states this consummatory AP reduces per step"
    )


def _pattern(value: object) -> PatternSpec:
    """Validate an action pattern with the model of its kind, looked up in the registry."""
    if isinstance(value, PatternSpec):
        return value
    kinds = registry.pattern_names()
    if not isinstance(value, dict):
        message = f"an action pattern is a mapping with one of: {', '.join(kinds)}"
        raise PydanticCustomError("pattern_kind", "{message}", {"message": message})
    keys = [k for k in value if k != "reduces"]
    found = [k for k in keys if k in kinds]
    if len(found) == 1:
        return cast(PatternSpec, registry.pattern(found[0]).model.model_validate(value))
    if found:
        message = f"an action pattern has exactly one kind, not {' and '.join(found)}"
    elif keys:
        message = registry.unknown("action-pattern kind", str(keys[0]), kinds)
    else:
        message = f"an action pattern needs one of: {', '.join(kinds)}"
    raise PydanticCustomError("pattern_kind", "{message}", {"message": message})


#: An action pattern of any registered kind (:mod:`ethobt.dsl.registry`).
ActionPatternSpec = Annotated[PatternSpec, PlainValidator(_pattern), SerializeAsAny()]


class LearnedProvenance(Strict):
    """Where a learned DBM came from (Fig. 8 of the ASM paper)."""

    reliability: float = Field(ge=0.0, le=1.0)
    episodes: int = Field(ge=0)
    method: str | None = None


class DbmSpec(Strict):
    """A dynamic behavioural motivation: PF, releaser and AP of one node (Fig. 3)."""

    name: Name
    pf: Name
    ap: Name
    releaser: Name | None = Field(None, description="defaults to the DBM's own PF")
    next: Name | None = Field(None, description="child towards the goal; default: next item")
    learned: LearnedProvenance | None = None

    @property
    def releaser_name(self) -> str:
        return self.releaser or self.pf


class SbmLearningSpec(Strict):
    """What DBM-sequence learning (Sec. 5.5 of the ASM paper) may use for one SBM."""

    pfs: list[Name] = Field(
        min_length=1, description="PFs whose pattern of activity is the learning state"
    )
    aps: list[Name] = Field(min_length=1, description="action patterns the learner may run")
    starts: list[Name] = Field(
        default_factory=list, description="start configurations, alternated per episode"
    )


class SbmSpec(Strict):
    """A static behavioural motivation: one task (eq. (5), Fig. 4)."""

    drives: list[Name] = Field(default_factory=list, description="internal states, sum V_IS")
    perception: list[Name] = Field(default_factory=list, description="PFs, sum V_PF")
    effect_gain: float = Field(0.1, ge=0.0)
    goal: Name | None = Field(None, description="PF whose activity means the task is done")
    terminal: bool = Field(True, description="reaching the goal ends the run")
    explore: Name | None = Field(None, description="AP run when no DBM is active (Fig. 5)")
    dbms: list[DbmSpec] = Field(default_factory=list)
    learn: SbmLearningSpec | None = Field(None, description="DBM-sequence learning (Sec. 5.5)")


class StateFeature(Strict):
    """One discretised feature of a state encoder: bin index of an expression."""

    name: Name
    value: Expr
    bins: list[float] = Field(min_length=1, description="increasing bin edges")

    @field_validator("bins")
    @classmethod
    def _increasing(cls, bins: list[float]) -> list[float]:
        if any(hi <= lo for lo, hi in zip(bins, bins[1:], strict=False)):
            raise ValueError("bin edges must be strictly increasing")
        return bins


class ExplorationSpec(Strict):
    """How a learner explores: softmax over its values, or epsilon-greedy."""

    kind: Literal["softmax", "epsilon"] = "softmax"
    temperature: float = Field(0.1, gt=0.0)
    epsilon: float = Field(0.1, ge=0.0, le=1.0)


def _known_method(name: str) -> str:
    if name not in registry.learner_names():
        message = registry.unknown("learning method", name, registry.learner_names())
        raise PydanticCustomError("learning_method", "{message}", {"message": message})
    return name


class LearningSpec(Strict):
    """Settings of SPRL (Fig. 6) and the baselines."""

    method: Annotated[str, AfterValidator(_known_method)] = "sprl"
    alpha: float = Field(0.8, gt=0.0, le=1.0)
    gamma: float = Field(0.8, ge=0.0, le=1.0)
    eta: float = Field(0.2, ge=0.0, le=1.0)
    threshold: float = Field(0.8, ge=0.0, le=1.0, description="v_LTM needed to insert a DBM")
    episodes: int = Field(
        200,
        ge=1,
        description="budget of learning episodes; learning stops earlier once the learned "
        "behaviour reaches its goal from every start for every check seed",
    )
    check_seeds: int = Field(
        3, ge=1, description="world seeds of the stopping rule and of the write-back check"
    )
    max_steps: int = Field(300, ge=1, description="time bound of one learning episode")
    planning_steps: int = Field(10, ge=0, description="Dyna-Q planning steps per real step")
    ap_max_steps: int = Field(
        40, ge=1, description="primitives one AP may run in DBM-sequence learning (Sec. 5.5)"
    )
    hold: int = Field(
        1,
        ge=1,
        description="AP learning: repeat a chosen primitive until the state changes, "
        "at most this many times (1: choose every step)",
    )
    exploration: ExplorationSpec = ExplorationSpec()


class Task(Strict):
    """A whole task file."""

    schema_: str | None = Field(None, alias="$schema")
    ethobt: Literal[1] = Field(description="DSL version")
    name: Name
    description: str | None = None
    world: WorldSpec = WorldSpec()
    primitives: dict[Name, PrimitiveSpec] = Field(
        default_factory=_table2,
        description="primitive actions; they add to (or, by name, override) the ten of Table 2 "
        "unless primitives_replace_defaults is true",
    )
    primitives_replace_defaults: bool = Field(
        False, description="true: primitives is the whole set, without the ten of Table 2"
    )
    perception: dict[Name, Expr] = Field(default_factory=dict, description="perception filters")
    releasers: dict[Name, Expr] = Field(default_factory=dict)
    internal_states: dict[Name, InternalStateSpec] = Field(default_factory=dict)
    state_encoders: dict[Name, list[StateFeature]] = Field(default_factory=dict)
    action_patterns: dict[Name, ActionPatternSpec] = Field(default_factory=dict)
    sbms: dict[Name, SbmSpec] = Field(min_length=1)
    learning: LearningSpec = LearningSpec()

    @field_validator("ethobt", mode="before")
    @classmethod
    def _supported(cls, version: object) -> object:
        if version not in DSL_VERSIONS or isinstance(version, bool):
            supported = ", ".join(map(str, DSL_VERSIONS))
            raise PydanticCustomError(
                "dsl_version",
                "unsupported DSL version {version} (this ethobt reads version {supported})",
                {"version": repr(version), "supported": supported},
            )
        return version

    @model_validator(mode="after")
    def _with_table2(self) -> Task:
        """A task's ``primitives:`` extends the ten of Table 2, in their order, then its own
        (docs/dsl.md "Primitives"); ``primitives_replace_defaults: true`` keeps only its own."""
        if not self.primitives_replace_defaults:  # not setattr: the field stays unset if unset
            self.__dict__["primitives"] = {**_table2(), **self.primitives}
        return self

    def primitive_table(self) -> dict[str, Primitive]:
        """The primitives a world must accept for this task."""
        return {n: Primitive(p.forward, p.turn) for n, p in self.primitives.items()}


def pattern_kind(ap: PatternSpec) -> registry.PatternKind[Any]:
    """The registered kind of a validated action pattern."""
    return registry.pattern_of(type(ap))


def dbm_children(sbm: SbmSpec) -> list[int | None]:
    """Index of each DBM's child (docs/dsl.md "DBM order"); ``None`` for a goal leaf."""
    index = {d.name: i for i, d in enumerate(sbm.dbms)}
    children: list[int | None] = []
    for i, dbm in enumerate(sbm.dbms):
        if "next" in dbm.model_fields_set:
            children.append(None if dbm.next is None else index.get(dbm.next))
        else:
            children.append(i + 1 if i + 1 < len(sbm.dbms) else None)
    return children
