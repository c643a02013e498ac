"""The spec models: defaults, units, ranges and cross-field rules."""

from __future__ import annotations

import math

import pytest
from pydantic import ValidationError

from roachevo.spec.model import Spec, cross_field_problems, leg_ratios
from roachevo.spec.robot import TipSpec


def test_defaults_are_the_thesis_settings() -> None:
    spec = Spec()
    assert spec.episode.steps == 800
    assert spec.episode.control_timestep == pytest.approx(0.003)
    assert spec.episode.duration == pytest.approx(2.4)
    assert spec.evolution.generations == 50
    assert [(t.metric, t.weight) for t in spec.objective.terms] == [
        ("cost_of_transport", 0.025),
        ("deviation", 1.0),
    ]
    assert spec.constraints.max_leg_volume_ratio == 0.25
    assert spec.constraints.max_leg_mass_ratio == 0.20
    assert spec.robot.redesigned_legs == ["front_left", "front_right"]
    assert spec.optimiser.kind == "reinforce"


def test_every_field_has_a_description() -> None:
    """Editors show descriptions; a field without one is a hole in the docs."""
    from pydantic import BaseModel

    seen: set[type] = set()

    def walk(model: type[BaseModel]) -> None:
        if model in seen:
            return
        seen.add(model)
        for name, field in model.model_fields.items():
            assert field.description, f"{model.__name__}.{name} has no description"
        for sub in model.__subclasses__():
            walk(sub)

    from roachevo.spec import base

    walk(base.SpecModel)
    assert len(seen) > 20


def test_models_are_frozen() -> None:
    spec = Spec()
    with pytest.raises(ValidationError):
        spec.seed = 3  # type: ignore[misc]


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_numbers_rejected(bad: float) -> None:
    with pytest.raises(ValidationError):
        Spec.model_validate({"robot": {"body": {"mass": bad}}})


def test_numbers_from_strings_are_coerced() -> None:
    spec = Spec.model_validate({"robot": {"max_torque": "1e-1"}})
    assert spec.robot.max_torque == pytest.approx(0.1)


def test_sphere_width_defaults_to_height_and_must_match() -> None:
    tip = TipSpec(primitive="sphere", height=0.02, mass=0.01, spring_constant=0.1, joints=1)
    assert tip.tip_width == 0.02
    with pytest.raises(ValidationError, match="one diameter"):
        TipSpec(
            primitive="sphere", height=0.02, width=0.03, mass=0.01, spring_constant=0.1, joints=1
        )


def test_discriminated_union_rejects_foreign_option() -> None:
    with pytest.raises(ValidationError) as info:
        Spec.model_validate({"optimiser": {"kind": "reinforce", "parents": 3}})
    errors = info.value.errors()
    assert [e["type"] for e in errors] == ["extra_forbidden"]
    assert errors[0]["loc"][-1] == "parents"


def test_genetic_parents_cannot_exceed_population() -> None:
    with pytest.raises(ValidationError, match="parents"):
        Spec.model_validate({"optimiser": {"kind": "genetic", "population": 4, "parents": 4}})


def test_address_only_for_ray() -> None:
    with pytest.raises(ValidationError, match="only used by backend 'ray'"):
        Spec.model_validate({"evaluation": {"backend": "serial", "address": "auto"}})
    Spec.model_validate({"evaluation": {"backend": "ray", "address": "auto"}})


def test_initial_design_outside_bounds_is_located() -> None:
    data = {
        "design_space": {
            "primitives": ["cube", "sphere"],
            "initial": {
                "primitive": "cylinder",
                "height": 0.2,
                "width": 0.01,
                "mass": 0.01,
                "spring_constant": 0.1,
                "joints": 1,
            },
        }
    }
    spec = Spec.model_validate(data, context={"defer_cross_checks": True})
    problems = dict(cross_field_problems(spec))
    assert ("design_space", "initial", "primitive") in problems
    assert "0.2 m is outside [0.004, 0.05]" in problems[("design_space", "initial", "height")]
    with pytest.raises(ValidationError):
        Spec.model_validate(data)


def test_leg_ratio_geometry() -> None:
    spec = Spec()
    vol, mass = leg_ratios(spec, "cube", 0.02, 0.03, 0.01, 2)
    body = 0.15 * 0.06 * 0.03
    spoke = math.pi * 0.003**2 * (0.035 + 2 * 0.006)
    assert vol == pytest.approx((spoke + 0.02 * 0.03 * 0.03) / body)
    assert mass == pytest.approx((0.003 + 0.01) / 0.2)


def test_unsatisfiable_space_says_which_constraint_and_by_how_much() -> None:
    data = {
        "design_space": {"tip_mass": {"min": 0.05, "max": 0.06}},
        "constraints": {"max_leg_mass_ratio": 0.2},
    }
    spec = Spec.model_validate(data, context={"defer_cross_checks": True})
    [(loc, message)] = cross_field_problems(spec)
    assert loc == ("design_space",)
    # (0.003 + 0.05) / 0.2 = 0.265, over the 0.2 limit by 0.065
    assert "max_leg_mass_ratio" in message
    assert "0.2650" in message
    assert "over by 0.0650" in message


def test_volume_satisfiability_uses_smallest_allowed_primitive() -> None:
    # 4 cm cubes break the volume limit, 4 cm spheres do not: only spheres allowed -> fine.
    big = {"min": 0.045, "max": 0.05}
    spheres = {"design_space": {"tip_height": big, "tip_width": big, "primitives": ["sphere"]}}
    cubes = {"design_space": {"tip_height": big, "tip_width": big, "primitives": ["cube"]}}
    assert cross_field_problems(Spec.model_validate(spheres)) == []
    spec = Spec.model_validate(cubes, context={"defer_cross_checks": True})
    [(_, message)] = cross_field_problems(spec)
    assert "max_leg_volume_ratio" in message


def test_duplicate_legs_and_metrics_rejected() -> None:
    with pytest.raises(ValidationError, match="repeated: front_left"):
        Spec.model_validate({"robot": {"redesigned_legs": ["front_left", "front_left"]}})
    terms = [{"metric": "deviation", "weight": 1}, {"metric": "deviation", "weight": 2}]
    with pytest.raises(ValidationError, match="repeated: deviation"):
        Spec.model_validate({"objective": {"terms": terms}})
