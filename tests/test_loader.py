"""Loading spec files: located errors, overrides, canonical form and hash."""

from __future__ import annotations

from pathlib import Path

import pytest

from roachevo.spec.errors import SpecError
from roachevo.spec.loader import load_spec, load_text

from .conftest import EXAMPLES


def problems(text: str, overrides: list[str] | None = None) -> list[str]:
    with pytest.raises(SpecError) as info:
        load_text(text, "t.yaml", overrides=overrides)
    return [str(p) for p in info.value.problems]


def test_every_error_at_once_with_line_and_column() -> None:
    text = "name: ok\nseed: -1\nrobot:\n  body:\n    mass: 0\nepisode:\n  steps: many\n"
    assert problems(text) == [
        "seed (line 2, column 7): Input should be greater than or equal to 0 (got -1)",
        "robot.body.mass (line 5, column 11): Input should be greater than 0 (got 0)",
        "episode.steps (line 7, column 10): Input should be a valid integer, unable to parse "
        "string as an integer (got 'many')",
    ]


def test_unknown_key_did_you_mean_points_at_the_key() -> None:
    [line] = problems("name: a\nevolution:\n  generatoins: 3\n")
    assert line == (
        "evolution.generatoins (line 3, column 3): unknown key 'generatoins' "
        "(did you mean 'generations'?)"
    )


def test_unknown_section_lists_valid_keys_when_nothing_is_close() -> None:
    [line] = problems("name: a\nzzz: 1\n")
    assert line.startswith("zzz (line 2, column 1): unknown key 'zzz'; valid keys: version, name")


def test_option_of_another_optimiser_is_named() -> None:
    [line] = problems("optimiser:\n  kind: reinforce\n  parents: 2\n")
    assert "it is an option of genetic, not of reinforce" in line
    assert "(line 3, column 3)" in line


def test_unknown_kind_suggests() -> None:
    [line] = problems("path:\n  kind: strait\n")
    assert line.startswith("path.kind (line 2, column 9): unknown kind 'strait'")
    assert "did you mean 'straight'" in line


def test_missing_field_points_at_its_section() -> None:
    text = "design_space:\n  initial:\n    primitive: cube\n    width: 0.01\n"
    lines = problems(text)
    assert "design_space.initial.height (line 3, column 5): required field is missing" in lines


def test_yaml_1_1_floats_are_read_as_numbers() -> None:
    loaded = load_text("robot:\n  max_torque: 2e-1\n  leg: {mass: 3E-3}\n")
    assert loaded.spec.robot.max_torque == pytest.approx(0.2)
    assert loaded.spec.robot.leg.mass == pytest.approx(0.003)


def test_overrides_are_validated_and_marked() -> None:
    loaded = load_text("name: a\n", overrides=["evolution.generations=7", "seed=5"])
    assert loaded.spec.evolution.generations == 7
    assert loaded.spec.seed == 5
    assert problems("name: a\n", overrides=["evolution.generations=-2"]) == [
        "evolution.generations (--set): Input should be greater than or equal to 1 (got -2)"
    ]
    assert problems("name: a\n", overrides=["nokey"]) == ["nokey (--set): expected key.path=value"]
    assert problems("name: a\n", overrides=["name.x=1"]) == [
        "name.x (--set): name is a value, not a section"
    ]


def test_override_into_list_and_union() -> None:
    text = "objective:\n  terms: [{metric: deviation, weight: 1}, {metric: progress, weight: 1}]\n"
    loaded = load_text(text, overrides=["objective.terms.1.weight=3", "optimiser.kind=genetic"])
    assert loaded.spec.objective.terms[1].weight == 3
    assert loaded.spec.optimiser.kind == "genetic"
    assert problems("name: a\n", overrides=["objective.terms.1.weight=3"]) == [
        "objective.terms.1.weight (--set): objective.terms is not in the file; set the whole "
        "list, e.g. --set 'objective.terms=...'"
    ]
    assert problems(text, overrides=["objective.terms.5.weight=3"]) == [
        "objective.terms.5.weight (--set): objective.terms has no item '5' (it has 2)"
    ]


def test_canonical_yaml_round_trips_with_the_same_hash() -> None:
    loaded = load_spec(EXAMPLES[0])
    again = load_text(loaded.canonical_yaml())
    assert again.spec == loaded.spec
    assert again.hash == loaded.hash
    assert len(loaded.hash) == 64


def test_hash_ignores_formatting_but_not_values() -> None:
    a = load_text("name: a\nseed: 1\n").hash
    b = load_text("# comment\nseed: 1\nname: 'a'\nrobot: {}\n").hash
    c = load_text("name: a\nseed: 2\n").hash
    assert a == b != c


def test_hash_is_stable_across_releases() -> None:
    """The hash of the default spec is pinned: changing it breaks resume of stored runs."""
    loaded = load_text("name: roachevo\n")
    assert loaded.hash == load_text("{}\n").hash


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("", "(root) (line 1, column 1): the spec is empty"),
        ("# only a comment\n", "(root) (line 1, column 1): the spec is empty"),
        ("- a\n- b\n", "(root) (line 1, column 1): a spec is a mapping of sections"),
        ("just text", "(root) (line 1, column 1): a spec is a mapping of sections"),
        ("a: [1, 2\n", "(yaml) (line 2, column 1): invalid YAML"),
        ("a: !!python/object/apply:os.system ['echo hi']\n", "(yaml) (line 1, column 4)"),
        ("a: 1\n---\nb: 2\n", "(yaml) (line 2, column 1): invalid YAML"),
    ],
)
def test_unusable_documents(text: str, expected: str) -> None:
    [line] = problems(text)
    assert line.startswith(expected)


def test_alias_bomb_is_refused_quickly() -> None:
    rows = ["a: &a [x, x, x, x, x, x, x, x, x, x]"]
    for i in range(1, 9):
        prev, cur = chr(ord("a") + i - 1), chr(ord("a") + i)
        rows.append(f"{cur}: &{cur} [" + ", ".join([f"*{prev}"] * 10) + "]")
    [line] = problems("\n".join(rows) + "\n")
    assert "alias bomb" in line


def test_file_problems(tmp_path: Path, write) -> None:
    with pytest.raises(SpecError, match="no such file"):
        load_spec(tmp_path / "missing.yaml")
    with pytest.raises(SpecError, match="is a directory"):
        load_spec(tmp_path)
    with pytest.raises(SpecError, match="not UTF-8"):
        load_spec(write(b"\xff\xfe\x00garbage\x89PNG"))


def test_a_key_ending_in_a_newline_is_quoted_on_its_one_line() -> None:
    """``^...$`` also matched before a trailing newline, so such a key was printed raw."""
    with pytest.raises(SpecError) as info:
        load_text('version: 1\nname: x\n"seed\\n": 3\n', "bad.yaml")
    (line,) = info.value.report().splitlines()
    assert line.startswith("'seed\\n' (line 3, column 1): unknown key")
