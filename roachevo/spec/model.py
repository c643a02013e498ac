"""The whole spec of a run and its cross-field rules."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, ValidationInfo, model_validator

from roachevo.spec.atlas import AtlasSpec, atlas_problems
from roachevo.spec.base import Seed, SpecModel
from roachevo.spec.conditions import TERRAIN_CONDITION_KINDS, Conditions, MetricsSpec
from roachevo.spec.conditions import bounds as condition_bounds
from roachevo.spec.contact import ContactSpec
from roachevo.spec.geometry import body_volume, spoke_volume, tip_volume
from roachevo.spec.robot import RobotSpec, TipSpec
from roachevo.spec.run import (
    RESTART_DEFAULTS,
    EvaluationSpec,
    EvolutionSpec,
    Optimiser,
    OutputSpec,
    ReinforceOptions,
    ValidationSpec,
    pruning_problems,
)
from roachevo.spec.search import (
    Constraints,
    DesignSpace,
    Objective,
    ParetoObjective,
    WeightedObjective,
)
from roachevo.spec.world import (
    MAX_ROUGH_AMPLITUDE,
    Controller,
    EpisodeSpec,
    FlatTerrain,
    LineSensor,
    Path,
    PurePursuit,
    RoughTerrain,
    StraightPath,
    Terrain,
)

SPEC_VERSION = 1
NAME_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9._-]{0,99}$"
DEFER_CROSS_CHECKS = "defer_cross_checks"

Loc = tuple[str | int, ...]
Problem = tuple[Loc, str]


class Spec(SpecModel):
    """A roachevo experiment: scenario, design space, objective, optimiser and run settings."""

    version: Literal[1] = Field(1, description="Spec format version.")
    name: Annotated[str, Field(pattern=NAME_PATTERN)] = Field(
        "roachevo",
        description="Run name: letters, digits, '.', '_' and '-', used as the run directory.",
    )
    description: str = Field("", max_length=10_000, description="Free text for humans.")
    seed: Seed = Field(0, description="Run seed: every random draw of the run flows from it.")
    robot: RobotSpec = Field(default_factory=RobotSpec, description="The hexapod.")
    terrain: Terrain = Field(default_factory=FlatTerrain, description="Ground to crawl on.")
    path: Path = Field(default_factory=StraightPath, description="Path drawn on the floor.")
    episode: EpisodeSpec = Field(default_factory=EpisodeSpec, description="One evaluation.")
    contact: ContactSpec = Field(
        default_factory=ContactSpec,
        description="Robot-ground contact model (MuJoCo solref, condim).",
    )
    conditions: Conditions = Field(
        default_factory=Conditions,
        description=(
            "What varies between episodes: each entry a number, a {min, max} range or a list "
            "to choose from, drawn per episode from its seed (none set: nothing varies)."
        ),
    )
    metrics: MetricsSpec = Field(default_factory=MetricsSpec, description="How metrics measure.")
    controller: Controller = Field(default_factory=PurePursuit, description="Path follower.")
    design_space: DesignSpace = Field(default_factory=DesignSpace, description="Search space.")
    constraints: Constraints = Field(default_factory=Constraints, description="Feasibility.")
    objective: Objective = Field(
        default_factory=WeightedObjective,
        description="What is minimised: a weighted sum, or a Pareto front of 2-3 metrics.",
    )
    optimiser: Optimiser = Field(
        default_factory=ReinforceOptions, description="Inner optimiser of each generation."
    )
    evolution: EvolutionSpec = Field(default_factory=EvolutionSpec, description="Outer loop.")
    evaluation: EvaluationSpec = Field(default_factory=EvaluationSpec, description="Execution.")
    validation: ValidationSpec = Field(
        default_factory=ValidationSpec, description="Held-out validation at the end of a run."
    )
    atlas: AtlasSpec | None = Field(
        None,
        description=(
            "Keep the best design of every cell (tip shape x joints, ...) and validate each: "
            "docs/atlas.md; null = no atlas (optimiser map_elites needs one)."
        ),
    )
    output: OutputSpec = Field(default_factory=OutputSpec, description="Storage.")

    @property
    def episodes_vary(self) -> bool:
        """Whether two episodes of a design can differ: varied conditions, or the line
        sensor's own noise (``controller.noise``, seeded per episode)."""
        sensor_noise = isinstance(self.controller, LineSensor) and self.controller.noise > 0.0
        overridden = self.conditions.sensing.line_noise is not None
        return self.conditions.vary or (sensor_noise and not overridden)

    @property
    def common_conditions(self) -> bool:
        """Whether designs of an iteration share episode seeds (paired comparisons)."""
        flag = self.evaluation.common_conditions
        return self.episodes_vary if flag is None else flag

    @property
    def pareto(self) -> bool:
        """Whether the objective is a front of several metrics."""
        return isinstance(self.objective, ParetoObjective)

    @model_validator(mode="after")
    def _resolve_restart(self) -> Spec:
        if self.evolution.restart is None:
            restart = RESTART_DEFAULTS[self.optimiser.kind]
            evolution = self.evolution.model_copy(update={"restart": restart})
            object.__setattr__(self, "evolution", evolution)
        return self

    @model_validator(mode="after")
    def _cross_checks(self, info: ValidationInfo) -> Spec:
        if info.context and info.context.get(DEFER_CROSS_CHECKS):
            return self
        problems = cross_field_problems(self)
        if problems:
            raise ValueError("; ".join(f"{_dotted(loc)}: {msg}" for loc, msg in problems))
        return self


def _dotted(loc: Loc) -> str:
    return ".".join(str(p) for p in loc) or "(root)"


def cross_field_problems(spec: Spec) -> list[Problem]:
    """Rules that span sections, each as ``(location, message)``; empty when all hold."""
    problems = _initial_design_problems(spec)
    problems += _satisfiability_problems(spec)
    problems += _condition_problems(spec)
    problems += _objective_problems(spec)
    problems += _drivetrain_problems(spec)
    problems += _atlas_problems(spec)
    episodes, vary, common = spec.evaluation.episodes, spec.episodes_vary, spec.common_conditions
    problems += pruning_problems(spec.optimiser, episodes, vary, common, spec.pareto)
    return problems


def _atlas_problems(spec: Spec) -> list[Problem]:
    """An atlas's axes must be genes (or metrics) of the run; map_elites needs an atlas."""
    kind = spec.optimiser.kind
    if spec.atlas is None:
        if kind == "map_elites":
            message = "map_elites fills an atlas: add an atlas section (e.g. {cells: [primitive]})"
            return [(("optimiser", "kind"), message)]
        return []
    return [
        (("atlas", where), message)
        for where, message in atlas_problems(spec.atlas, spec.design_space, kind)
    ]


PER_SIDE_EXCLUDES = ("duty_factor", "stance_sweep")  # gait genes that need independent hips


def _drivetrain_problems(spec: Spec) -> list[Problem]:
    """A servo-only condition on DC motors (it would do nothing), and gait genes that one motor
    per side cannot walk: its three legs turn together at the motor's speed, so no leg can
    have a stance and a swing speed of its own."""
    drive = spec.robot.drivetrain
    gait = spec.design_space.gait
    out: list[Problem] = []
    if drive.kind == "dc_motor" and spec.conditions.robot.torque_scale is not None:
        out.append(
            (
                ("conditions", "robot", "torque_scale"),
                "scales the servo's torque limit, which robot.drivetrain dc_motor does not "
                "have (its torque comes from the supply voltage and the motor's constants)",
            )
        )
    if drive.kind != "dc_motor" or drive.coupling != "per_side" or gait is None:
        return out
    return out + [
        (
            ("design_space", "gait", name),
            "needs independent hips; robot.drivetrain.coupling per_side turns each side's "
            "three legs together (use coupling per_leg, or drop this gene)",
        )
        for name in PER_SIDE_EXCLUDES
        if getattr(gait, name) is not None
    ]


MULTI_OBJECTIVE = ("nsga2", "motpe")


def _objective_problems(spec: Spec) -> list[Problem]:
    """Which optimisers can search a front, and how."""
    kind = spec.optimiser.kind
    if kind in MULTI_OBJECTIVE and not spec.pareto:
        message = f"{kind!r} searches a front: set objective.kind 'pareto' (or use 'tpe')"
        return [(("optimiser", "kind"), message)]
    if spec.pareto and kind not in MULTI_OBJECTIVE and spec.evolution.restart == "never":
        message = (
            f"a pareto objective with {kind!r} draws a new scalarisation per generation, which "
            "needs restart 'per_generation'; or use nsga2 / motpe"
        )
        return [(("evolution", "restart"), message)]
    return []


def spec_warnings(spec: Spec) -> list[str]:
    """Valid but probably unintended settings, one line each."""
    out = []
    if spec.evaluation.episodes > 1 and not spec.episodes_vary:
        out.append(
            f"evaluation.episodes is {spec.evaluation.episodes} but no condition varies: every "
            "episode of a design will be identical (add a conditions: section, or use 1)"
        )
    return out


def _condition_problems(spec: Spec) -> list[Problem]:
    """Conditions that the scenario cannot apply, or a payload beyond the mass budget."""
    out = _terrain_condition_problems(spec)
    if spec.conditions.sensing.line_noise is not None and not isinstance(
        spec.controller, LineSensor
    ):
        loc = ("conditions", "sensing", "line_noise")
        out.append((loc, f"needs controller.kind 'line_sensor', not {spec.controller.kind!r}"))
    payload = spec.conditions.robot.payload
    if payload is not None:
        limit = spec.constraints.max_payload_ratio * spec.robot.body.mass
        heaviest = condition_bounds(payload)[1]
        if heaviest > limit:
            loc = ("conditions", "robot", "payload")
            out.append(
                (
                    loc,
                    f"up to {heaviest:g} kg breaks the payload budget: max_payload_ratio "
                    f"{spec.constraints.max_payload_ratio:g} x body mass "
                    f"{spec.robot.body.mass:g} kg = {limit:g} kg",
                )
            )
    return out


def _terrain_condition_problems(spec: Spec) -> list[Problem]:
    """Terrain conditions that do not apply to ``terrain.kind``, or that the rough map
    cannot take (bumps above its amplitude limit, or too small for its grid)."""
    out: list[Problem] = []
    terrain, kind = spec.conditions.terrain, spec.terrain.kind
    for name, kinds in TERRAIN_CONDITION_KINDS.items():
        if getattr(terrain, name) is not None and kind not in kinds:
            where = " or ".join(repr(k) for k in kinds)
            message = f"applies to terrain.kind {where} only, but terrain.kind is {kind!r}"
            out.append((("conditions", "terrain", name), message))
    if isinstance(spec.terrain, RoughTerrain):
        if terrain.amplitude is not None:
            highest = condition_bounds(terrain.amplitude)[1]
            if highest > MAX_ROUGH_AMPLITUDE:
                message = f"up to {highest:g} m exceeds rough's limit {MAX_ROUGH_AMPLITUDE:g} m"
                out.append((("conditions", "terrain", "amplitude"), message))
        if terrain.correlation_length is not None:
            lowest = condition_bounds(terrain.correlation_length)[0]
            if spec.terrain.resolution > lowest / 2:
                message = (
                    f"down to {lowest:g} m is too fine for terrain.resolution "
                    f"{spec.terrain.resolution:g} m: needs >= 2 x resolution"
                )
                out.append((("conditions", "terrain", "correlation_length"), message))
    return out


def _declared_initial_problems(spec: Spec, tip: TipSpec) -> list[Problem]:
    """Explicit initial tip values in a declared space: inside the front genes' ranges."""
    loc: Loc = ("design_space", "initial")
    front = spec.design_space.groups.front if spec.design_space.groups else None
    if front is None:
        return [(loc, "explicit tip values need front genes (design_space.groups.front)")]
    out: list[Problem] = []
    if front.primitive is not None and tip.primitive not in front.primitive:
        allowed = ", ".join(front.primitive)
        out.append((loc + ("primitive",), f"{tip.primitive!r} is not among primitive ({allowed})"))
    values = [("height", "tip_height", tip.height), ("mass", "tip_mass", tip.mass)]
    values.append(("spring_constant", "spring_constant", tip.spring_constant))
    if tip.primitive != "sphere":
        values.append(("width", "tip_width", tip.tip_width))
    for field, gene, value in values:
        bounds = getattr(front, gene)
        if bounds is not None and not bounds.min <= value <= bounds.max:
            text = f"{value:g} is outside {gene} [{bounds.min:g}, {bounds.max:g}]"
            out.append((loc + (field,), text))
    joints = front.joints
    if joints is not None and not joints.min <= tip.joints <= joints.max:
        out.append((loc + ("joints",), f"{tip.joints} is outside [{joints.min}, {joints.max}]"))
    return out


def _standard_start_problems(spec: Spec) -> list[Problem]:
    """``initial: standard`` needs the standard tip's primitive and joints among the choices
    (its continuous values are clipped into the bounds, as any start is)."""
    space, standard = spec.design_space, spec.robot.standard_tip
    if space.declared:
        front = space.groups.front if space.groups else None
        primitives = front.primitive if front else None
        joints = (front.joints.min, front.joints.max) if front and front.joints else None
    else:
        primitives, joints = list(space.primitives), (space.joints.min, space.joints.max)
    loc: Loc = ("design_space", "initial")
    out: list[Problem] = []
    if primitives is not None and standard.primitive not in primitives:
        out.append((loc, f"'standard': the standard tip's primitive {standard.primitive!r} is "
                    f"not among the allowed ({', '.join(primitives)})"))  # fmt: skip
    if joints is not None and not joints[0] <= standard.joints <= joints[1]:
        out.append((loc, f"'standard': the standard tip's {standard.joints} joints are outside "
                    f"[{joints[0]}, {joints[1]}]"))  # fmt: skip
    return out


def _initial_design_problems(spec: Spec) -> list[Problem]:
    space = spec.design_space
    tip = space.initial
    if tip == "standard":
        return _standard_start_problems(spec)
    if not isinstance(tip, TipSpec):
        return []
    if space.declared:
        return _declared_initial_problems(spec, tip)
    loc: Loc = ("design_space", "initial")
    out: list[Problem] = []
    if tip.primitive not in space.primitives:
        allowed = ", ".join(space.primitives)
        out.append((loc + ("primitive",), f"{tip.primitive!r} is not among primitives ({allowed})"))
    genes = [
        ("height", tip.height, space.tip_height, "m"),
        ("mass", tip.mass, space.tip_mass, "kg"),
        ("spring_constant", tip.spring_constant, space.spring_constant, "N m/rad"),
    ]
    if tip.primitive != "sphere":
        genes.append(("width", tip.tip_width, space.tip_width, "m"))
    for gene, value, bounds, unit in genes:
        if not bounds.contains(value):
            out.append(
                (loc + (gene,), f"{value:g} {unit} is outside [{bounds.min:g}, {bounds.max:g}]")
            )
    if not space.joints.min <= tip.joints <= space.joints.max:
        out.append(
            (loc + ("joints",), f"{tip.joints} is outside [{space.joints.min}, {space.joints.max}]")
        )
    if not out and spec.constraints.infeasible == "reject":
        vol, mass = leg_ratios(spec, tip.primitive, tip.height, tip.tip_width, tip.mass, tip.joints)
        out += _ratio_problems(spec, loc, vol, mass, "the initial design")
    return out


def leg_ratios(
    spec: Spec, primitive: str, height: float, width: float, mass: float, joints: int
) -> tuple[float, float]:
    """Volume and mass of one redesigned leg relative to the body's [-]."""
    tip = tip_volume(primitive, height, width)
    return leg_volume_ratio(spec, tip, joints), leg_mass_ratio(spec, mass)


def leg_volume_ratio(spec: Spec, tip_vol: float, joints: int) -> float:
    """(spoke + tip volume) of one redesigned leg / body volume [-]; under joint_placement
    ``extend`` joints lengthen the spoke, under ``split`` they divide it."""
    robot = spec.robot
    grow = joints * robot.leg.joint_spacing if robot.joint_placement == "extend" else 0.0
    reach = robot.leg.length + grow
    body = body_volume(robot.body.length, robot.body.width, robot.body.height)
    return (spoke_volume(reach, robot.leg.radius) + tip_vol) / body


def leg_mass_ratio(spec: Spec, tip_mass: float) -> float:
    """(spoke + tip mass) of one redesigned leg / body mass [-]."""
    return (spec.robot.leg.mass + tip_mass) / spec.robot.body.mass


def _ratio_problems(spec: Spec, loc: Loc, vol: float, mass: float, what: str) -> list[Problem]:
    limits = spec.constraints
    out: list[Problem] = []
    if vol >= limits.max_leg_volume_ratio:
        excess = vol - limits.max_leg_volume_ratio
        out.append(
            (
                loc,
                f"{what} has leg volume ratio {vol:.4f} >= max_leg_volume_ratio "
                f"{limits.max_leg_volume_ratio:g} (over by {excess:.4f})",
            )
        )
    if mass >= limits.max_leg_mass_ratio:
        excess = mass - limits.max_leg_mass_ratio
        out.append(
            (
                loc,
                f"{what} has leg mass ratio {mass:.4f} >= max_leg_mass_ratio "
                f"{limits.max_leg_mass_ratio:g} (over by {excess:.4f})",
            )
        )
    return out


def _satisfiability_problems(spec: Spec) -> list[Problem]:
    """A design space whose smallest, lightest design already breaks a constraint (the
    report's tip space; a declared space is checked when a run draws its first design)."""
    space = spec.design_space
    if space.declared:
        return []
    h, w = space.tip_height.min, space.tip_width.min
    smallest = min(tip_volume(p, h, h if p == "sphere" else w) for p in space.primitives)
    vol = leg_volume_ratio(spec, smallest, space.joints.min)
    mass = leg_mass_ratio(spec, space.tip_mass.min)
    what = "even the smallest, lightest design in the space"
    return _ratio_problems(spec, ("design_space",), vol, mass, what)
