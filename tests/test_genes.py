"""Genes from the spec (issue [8/10]): the registry, the genome it lays out, old runs."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from roachevo.cli.app import app
from roachevo.design.constraints import check, repair, sample_feasible
from roachevo.design.gene_table import REPORT_GENES, display_genes, gene_defaults, gene_value
from roachevo.design.genes import design_key
from roachevo.design.genome import DesignSpace, Genome
from roachevo.design.io import design_yaml, initial_design, load_design_file
from roachevo.design.legs import LegBuild, structure_mass, structure_volume
from roachevo.design.record import Design, LegDesign
from roachevo.evolve.candidates import distinct_best
from roachevo.spec.errors import SpecError
from roachevo.spec.geometry import c_leg_volume, spoke_volume, tip_volume
from roachevo.spec.loader import load_text, spec_hash
from roachevo.spec.model import Spec

from .conftest import EXAMPLES, ROOT, comparable_rows, run_rows

CODESIGN = """
version: 1
name: genes
terrain: {kind: flat}
path: {kind: straight, length: 0.5}
design_space:
  groups:
    front:
      tip_height: {min: 0.004, max: 0.03}
      tip_mass: {min: 0.001, max: 0.02, unit: kg}
      primitive: [cylinder, sphere, capsule, ellipsoid]
      joints: {min: 0, max: 2}
      spring_constant: {min: 0.01, max: 1.0}
      leg_shape: [spoke, c_leg]
      spoke_length: {min: 0.025, max: 0.05, scale: linear}
      arc_radius: {min: 0.015, max: 0.04}
      arc_angle: {min: 1.0, max: 3.0}
    rear:
      spoke_length: {min: 0.025, max: 0.05}
  gait:
    frequency: {min: 2.0, max: 5.0, unit: Hz}
    duty_factor: {min: 0.4, max: 0.7}
"""


def _spec(text: str = CODESIGN) -> Spec:
    return load_text(text, "genes.yaml").spec


def _problems(text: str) -> list[str]:
    with pytest.raises(SpecError) as info:
        load_text(text, "bad.yaml")
    return [p.message for p in info.value.problems]


def test_the_report_space_keeps_its_genome_layout_and_hash() -> None:
    spec = _spec("version: 1\nname: old\n")
    space = DesignSpace.of(spec)
    assert [g.name for g in space.genes] == [
        "front.tip_height",
        "front.tip_width",
        "front.tip_mass",
        "front.spring_constant",
        "front.primitive",
        "front.joints",
    ]
    assert (space.n_cont, space.cat_sizes) == (4, (3, 4))
    assert list(space.log) == [True] * 4  # every default range spans a factor >= 10
    genome = Genome(np.array([0.5, 0.25, 0.5, 0.0]), (1, 2))
    design = space.decode(genome)
    expected = (np.sqrt(0.004 * 0.05), 0.004 * 12.5**0.25, np.sqrt(0.001 * 0.05), 0.01)
    assert design == Design("cylinder", *(float(v) for v in expected), 2)
    assert design.to_dict().keys() == {
        "primitive", "height", "width", "mass", "spring_constant", "joints"
    }  # fmt: skip
    assert display_genes(spec.design_space) == REPORT_GENES


# spec hashes of the examples computed by roachevo at commit 88bc979, before genes were declared
HASHES_BEFORE_GENES = {
    "flat-curved.yaml": "fad91ea39720f801",
    "flat-straight.yaml": "043a9bd17d164110",
    "hilly-curved.yaml": "e966e2954cfef014",
    "hilly-straight.yaml": "1ede10c82ae454d2",
    "pareto-flat-straight.yaml": "c99533adc8ba402a",
    "pareto-hilly-straight.yaml": "401e8a9563b4b807",
    "quickstart.yaml": "b72f89a216ead4a6",
    "robust-flat-straight.yaml": "c484f16716451b9f",
    "robust-hilly-straight.yaml": "485ddc2c2140a9dc",
}


@pytest.mark.parametrize("name", sorted(HASHES_BEFORE_GENES))
def test_old_specs_keep_their_hash(name: str) -> None:
    path = ROOT / "examples" / name
    assert spec_hash(load_text(path.read_text(), str(path)).spec)[:16] == HASHES_BEFORE_GENES[name]


def test_declared_genes_lay_out_the_genome_in_catalogue_order() -> None:
    spec = _spec()
    space = DesignSpace.of(spec)
    names = [g.name for g in space.genes]
    assert names == [
        "front.tip_height",
        "front.tip_mass",
        "front.spring_constant",
        "front.spoke_length",
        "front.arc_radius",
        "front.arc_angle",
        "rear.spoke_length",
        "gait.frequency",
        "gait.duty_factor",
        "front.primitive",
        "front.joints",
        "front.leg_shape",
    ]
    assert space.cat_sizes == (4, 3, 2)
    by_name = {g.name: g for g in space.genes}
    assert by_name["front.tip_mass"].log and not by_name["front.spoke_length"].log
    assert by_name["gait.frequency"].unit == "Hz"
    rng = np.random.default_rng(0)
    for _ in range(200):
        design = space.decode(space.sample(rng))
        assert 0.004 <= design.height <= 0.03 and 2.0 <= design.gait_frequency <= 5.0
        assert design.rear is not None and 0.025 <= design.rear.spoke_length <= 0.05
        assert design.middle is None  # not a redesigned group
        assert design.width == (design.height if design.primitive == "sphere" else design.width)
        if design.primitive == "capsule":
            assert design.width <= design.height
        # the decoded design round-trips through the genome and through a design file
        again = space.decode(space.encode(design))
        assert space.same(again, design) or np.allclose(
            [v for v in _numbers(again)], [v for v in _numbers(design)], rtol=1e-9
        )


def _numbers(design: Design) -> list[float]:
    return [v for v in design.to_dict().values() if isinstance(v, float)]


GAIT_ONLY = """
version: 1
name: gait
terrain: {kind: flat}
path: {kind: straight, length: 0.5}
design_space:
  gait: {frequency: {min: 2.0, max: 5.0}}
"""


def test_gait_genes_join_the_reports_tip_genes_unless_groups_says_otherwise() -> None:
    # gait alone used to drop the report's six tip genes silently (a study's tips+gait arm
    # searched the gait only); `groups: {}` now says "no leg pair" explicitly
    space = DesignSpace.of(_spec(GAIT_ONLY))
    assert [g.name for g in space.genes] == [
        "front.tip_height",
        "front.tip_width",
        "front.tip_mass",
        "front.spring_constant",
        "gait.frequency",
        "front.primitive",
        "front.joints",
    ]
    rng = np.random.default_rng(1)
    designs = [space.decode(space.sample(rng)) for _ in range(20)]
    assert len({d.height for d in designs}) == 20 and len({d.gait_frequency for d in designs}) == 20
    alone = DesignSpace.of(_spec(GAIT_ONLY + "  groups: {}\n"))
    assert [g.name for g in alone.genes] == ["gait.frequency"]
    assert {alone.decode(alone.sample(rng)).height for _ in range(5)} == {0.008}


def test_a_gene_without_effect_is_dash_and_ignored_when_comparing() -> None:
    space = DesignSpace.of(_spec())
    rigid = Design("cylinder", 0.01, 0.008, 0.005, 0.1, 0, spoke_length=0.03)
    other_spring = Design("cylinder", 0.01, 0.008, 0.005, 0.9, 0, spoke_length=0.03)
    assert space.same(rigid, other_spring)  # the spring of a rigid tip does nothing
    jointed = Design("cylinder", 0.01, 0.008, 0.005, 0.1, 1, spoke_length=0.03)
    assert not space.same(
        jointed, Design("cylinder", 0.01, 0.008, 0.005, 0.9, 1, spoke_length=0.03)
    )
    assert gene_value("front.spring_constant", rigid.to_dict()) is None
    assert gene_value("front.spring_constant", jointed.to_dict()) == 0.1
    c_leg = Design(shape="c_leg", spoke_length=0.03)
    assert gene_value("front.spoke_length", c_leg.to_dict()) is None
    assert gene_value("front.arc_radius", c_leg.to_dict()) == 0.025
    assert gene_value("front.arc_radius", rigid.to_dict()) is None
    assert gene_value("rear.spoke_length", rigid.to_dict()) is None  # standard rear legs


def test_genes_a_design_leaves_to_the_robot_show_the_robots_value() -> None:
    spec = _spec(CODESIGN.replace("name: genes", "name: genes\nrobot: {gait_frequency: 4.0}"))
    defaults = gene_defaults(spec)
    standard = Design().to_dict()
    assert gene_value("front.spoke_length", standard, defaults) == 0.035  # robot.leg.length
    assert gene_value("gait.frequency", standard, defaults) == 4.0  # robot.gait_frequency
    assert gene_value("gait.duty_factor", standard, defaults) == 0.55  # the walker's default
    assert gene_value("rear.spoke_length", standard, defaults) == 0.035  # standard rear legs
    assert gene_value("rear.spring_constant", standard, defaults) is None  # rigid: no effect
    assert gene_value("front.spoke_length", standard) is None  # without the robot: unknown


def test_designs_differing_only_in_genes_without_effect_are_validated_once() -> None:
    rigid = Design("cylinder", 0.01, 0.008, 0.005, 0.1, 0).to_dict()
    other_spring = Design("cylinder", 0.01, 0.008, 0.005, 0.9, 0).to_dict()
    jointed = Design("cylinder", 0.01, 0.008, 0.005, 0.9, 1).to_dict()
    ball = Design("sphere", 0.01, 0.01, 0.005, 0.1, 0).to_dict()
    assert design_key(rigid) == design_key(other_spring) != design_key(jointed)
    rows = [(rigid, 0.5, 0), (other_spring, 0.4, 1), (jointed, 0.6, 1), (ball, 0.7, 2)]
    picked = distinct_best(rows, 3)
    assert [c.search_objective for c in picked] == [0.4, 0.6, 0.7]
    rear = Design(rear=LegDesign(spring_constant=0.3)).to_dict()
    assert design_key(rear) == design_key(Design(rear=LegDesign()).to_dict())


def test_bad_gene_declarations_are_refused_one_line_each() -> None:
    base = "version: 1\nname: bad\ndesign_space:\n"
    assert any(
        "groups.front" in m and "tip_mass" in m
        for m in _problems(base + "  tip_mass: {min: 0.001, max: 0.01}\n  groups: {front: {}}\n")
    )
    messages = _problems(
        base
        + "  gait:\n    duty_factor: {min: 0.05, max: 0.7}\n"
        + "    frequency: {min: 1, max: 4, unit: rad/s}\n"
    )
    assert any("duty_factor" in m and "[0.1, 0.9]" in m for m in messages)
    assert any("unit is 'Hz', not 'rad/s'" in m for m in messages)
    assert any(
        "log-scaled gene needs min > 0" in m
        for m in _problems(base + "  gait: {steering_gain: {min: 0, max: 0.5, scale: log}}\n")
    )
    assert any(
        "repeated: sphere" in m
        for m in _problems(base + "  groups: {rear: {primitive: [sphere, sphere]}}\n")
    )
    # a standard start the space cannot hold is refused before the run, not at its start
    for body in (
        "  initial: standard\n  groups: {front: {primitive: [sphere]}}\n",
        "  initial: standard\n  primitives: [sphere]\n",
    ):
        assert any("standard tip's primitive 'cylinder'" in m for m in _problems(base + body))


def test_constraints_weigh_every_group_with_the_structure_the_walker_builds() -> None:
    spec = _spec()
    build = LegBuild(0.035, 0.003, 0.003, 0.006)
    body_volume = 0.15 * 0.06 * 0.03
    # the report's leg: a cylinder spoke grown by the joints, at the fixed spoke mass
    old = Design("cube", 0.02, 0.01, 0.01, 0.1, 2)
    ratios = check(old, spec)
    assert ratios.volume_ratio == pytest.approx(
        (spoke_volume(0.035 + 2 * 0.006, 0.003) + tip_volume("cube", 0.02, 0.01)) / body_volume
    )
    assert ratios.mass_ratio == pytest.approx((0.003 + 0.01) / 0.2)
    # a C-leg: torus sector + caps at the standard spoke's density
    c_leg = LegDesign(shape="c_leg", arc_radius=0.03, arc_angle=2.5, thickness=0.005)
    arc = c_leg_volume(0.03, 2.5, 0.005)
    assert structure_volume(c_leg, build, 0.0) == pytest.approx(arc)
    assert structure_mass(c_leg, build, 0.0) == pytest.approx(
        0.003 / spoke_volume(0.035, 0.003) * arc
    )
    # the worst group sets the ratio: a heavy rear tip breaks the mass limit alone
    heavy_rear = Design(rear=LegDesign(mass=0.05))
    assert check(heavy_rear, spec).mass_ratio == pytest.approx((0.003 + 0.05) / 0.2)
    assert not check(heavy_rear, spec).feasible
    fixed = repair(Design(mass=0.05, rear=LegDesign(mass=0.002)), spec)
    assert check(fixed, spec).feasible and fixed.rear == LegDesign(mass=0.002)


def test_a_whole_design_round_trips_through_a_design_file(tmp_path: Path) -> None:
    design = Design(
        primitive="ellipsoid",
        height=0.02,
        width=0.012,
        joints=1,
        shape="c_leg",
        arc_radius=0.03,
        middle=LegDesign(primitive="capsule", height=0.02, width=0.01),
        rear=LegDesign(spoke_length=0.045),
        gait_frequency=4.0,
        duty=0.6,
    )
    path = tmp_path / "design.yaml"
    path.write_text(design_yaml(design))
    assert load_design_file(path) == design
    path.write_text("design:\n  primitive: capsule\n  height: 0.01\n  width: 0.02\n  mass: 0.01\n"
                    "  spring_constant: 0.1\n  joints: 0\n")  # fmt: skip
    with pytest.raises(SpecError) as info:
        load_design_file(path)
    assert "must not exceed its height" in str(info.value)


def test_the_json_schema_lists_every_catalogue_gene() -> None:
    schema = json.loads((ROOT / "schemas" / "roachevo-spec.schema.json").read_text())
    legs = schema["$defs"]["LegGenes"]["properties"]
    gait = schema["$defs"]["GaitGenes"]["properties"]
    from roachevo.spec.gene_catalog import GAIT_GENES, LEG_GENES

    assert set(legs) == {g.name for g in LEG_GENES}
    assert set(gait) == {g.name for g in GAIT_GENES}
    assert "[Hz]" in gait["frequency"]["description"]


def test_genes_of_every_example_decode_to_feasible_designs() -> None:
    for path in EXAMPLES:  # the spec examples (study files are checked in test_study.py)
        spec = load_text(path.read_text(), str(path)).spec
        space = DesignSpace.of(spec)
        rng = np.random.default_rng(0)
        for _ in range(5):
            design = space.decode(sample_feasible(space, spec, rng))
            assert check(design, spec).feasible, path.name
            # every declared gene holds a value inside its bounds
            for gene in space.cont_genes:
                assert gene.lo <= space.value(gene, design) <= gene.hi, (path.name, gene.name)
        start = space.decode(space.encode(initial_design(spec)))
        assert check(start, spec).feasible, path.name


def test_a_run_made_before_genes_were_declared_resumes_as_it_would_have(tmp_path: Path) -> None:
    """tests/fixtures/runs/v03-pareto was made by roachevo at commit 88bc979 (before issue
    [8/10]): NSGA-II, 2 generations, varied friction and gait phase. The rows file holds what
    that version wrote after resuming it to 3 generations."""
    run_dir = tmp_path / "v03-pareto"
    shutil.copytree(ROOT / "tests" / "fixtures" / "runs" / "v03-pareto", run_dir)
    runner = CliRunner()
    show = runner.invoke(app, ["show", str(run_dir), "--json"])
    assert show.exit_code == 0, show.output
    assert json.loads(show.stdout)["genes"] == list(REPORT_GENES)
    result = runner.invoke(app, ["resume", str(run_dir), "--generations", "3"])
    assert result.exit_code == 0, result.output
    expected = json.loads(
        (ROOT / "tests" / "fixtures" / "v03-pareto-3-generations.rows.json").read_text()
    )
    kinds = ("evaluations", "generations", "episodes", "fronts")
    got = [list(r) for r in run_rows(run_dir) if r[0] in kinds]

    assert comparable_rows(got) == comparable_rows(expected)


CODESIGN_TINY = [
    *("--set", "evolution.generations=2", "--set", "optimiser.population=4"),
    *("--set", "optimiser.iterations=1", "--set", "episode.steps=150"),
    *("--set", "evaluation.backend=serial", "--set", "evaluation.episodes=1"),
    *("--set", "validation.episodes=2", "--set", "validation.top_k=2"),
]


@pytest.mark.slow
def test_the_codesign_example_end_to_end_from_the_cli(tmp_path: Path) -> None:
    """run -> show -> compare -> report -> export, with declared genes; the exported robot
    steps in plain MuJoCo."""
    import mujoco

    runner = CliRunner()
    example = str(ROOT / "examples" / "codesign-rough.yaml")
    runs = tmp_path / "runs"
    for seed in (0, 1):
        result = runner.invoke(
            app, ["run", example, "--runs-dir", str(runs), "--set", f"seed={seed}",
                  "--set", f"name=cd-s{seed}", *CODESIGN_TINY],
        )  # fmt: skip
        assert result.exit_code == 0, result.output
    assert "shape" in result.stderr and "frequency" in result.stderr  # table rows (wrapped)
    show = json.loads(runner.invoke(app, ["show", str(runs / "cd-s0"), "--json"]).stdout)
    declared = [g.name for g in DesignSpace.of(load_text(
        (ROOT / "examples" / "codesign-rough.yaml").read_text(), "x").spec).genes]  # fmt: skip
    assert sorted(show["genes"]) == sorted(declared)
    assert show["gene_defaults"]["gait.frequency"] == 3.0
    compare = runner.invoke(
        app, ["compare", str(runs / "cd-s*"), str(runs / "cd-s0"), "--out", str(tmp_path / "c"),
              "--json"],
    )  # fmt: skip
    assert compare.exit_code == 0, compare.output
    params = json.loads(compare.stdout)["groups"][0]["parameters"]
    assert params["genes"] == show["genes"]
    assert sum(params["front.leg_shape"]["counts"].values()) == 2  # one best design per seed
    assert params["gait.frequency"]["unit"] == "Hz"
    assert 2.0 <= params["gait.frequency"]["min"] <= params["gait.frequency"]["max"] <= 5.0
    report = runner.invoke(app, ["report", str(runs / "cd-s0"), "--out", str(tmp_path / "r")])
    assert report.exit_code == 0, report.output
    assert (tmp_path / "r" / "genes.png").is_file()
    assert "Gait frequency" in (tmp_path / "r" / "report.md").read_text()
    export = runner.invoke(app, ["export", str(runs / "cd-s0"), "--out", str(tmp_path / "x")])
    assert export.exit_code == 0, export.output
    model = mujoco.MjModel.from_xml_path(str(tmp_path / "x" / "robot.xml"))
    data = mujoco.MjData(model)
    start = data.qpos[:3].copy()
    for _ in range(300):
        mujoco.mj_step(model, data)
    assert np.all(np.isfinite(data.qpos)) and not np.allclose(data.qpos[:3], start)
    exported = load_design_file(tmp_path / "x" / "design.yaml")
    assert exported.gait_frequency is not None and 2.0 <= exported.gait_frequency <= 5.0
