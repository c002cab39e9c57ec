"""Bad input becomes a named `tessera.TesseraError` carrying the kernel's message; nothing
is written by a failed export."""

import math
import os
from pathlib import Path

import numpy as np
import pytest

import tessera


def test_hierarchy_subclasses_the_builtins() -> None:
    for cls in (
        tessera.InputError,
        tessera.CurveError,
        tessera.CoincidentSitesError,
        tessera.FormatError,
        tessera.ParameterError,
        tessera.UnknownPresetError,
        tessera.BudgetError,
    ):
        assert issubclass(cls, tessera.TesseraError) and issubclass(cls, ValueError), cls
    assert issubclass(tessera.WriteError, OSError)
    assert issubclass(tessera.GeometryError, RuntimeError)
    assert issubclass(tessera.CancelledError, tessera.TesseraError)
    assert tessera.InputError.__module__ == "tessera"


def test_unknown_preset_lists_the_known_names() -> None:
    with pytest.raises(tessera.UnknownPresetError) as info:
        tessera.generate("no-such-preset")
    assert info.value.name == "no-such-preset"
    for spec in tessera.presets():
        assert spec.name in str(info.value)
    with pytest.raises(tessera.UnknownPresetError):
        tessera.preset("no-such-preset")


def test_unknown_parameter_names_the_key() -> None:
    with pytest.raises(tessera.ParameterError) as info:
        tessera.generate("hex-quad-hex", colour=3)
    assert (info.value.preset, info.value.key) == ("hex-quad-hex", "colour")
    assert "colour" in str(info.value)
    with pytest.raises(tessera.ParameterError):
        tessera.preset("hex-quad-hex").param("colour")


@pytest.mark.parametrize("value", ["four", None, True, float("nan"), float("inf")])
def test_parameter_values_must_be_finite_numbers(value: object) -> None:
    with pytest.raises(tessera.ParameterError) as info:
        tessera.generate("hex-quad-hex", n=value)
    assert info.value.key == "n"


def test_odd_rows_break_a_preset_rule() -> None:
    with pytest.raises(tessera.ParameterError, match="odd"):
        tessera.generate("hex-quad-hex", rows=5)


def line(x: float, y: float, dx: float = 0.0, t: float = 1.0) -> list[list[float]]:
    return [[x, y, 0.0], [x + dx, y, t]]


def test_nan_curve_names_the_curve() -> None:
    curves = [line(0.2, 0.2), line(0.7, 0.7), [[0.5, 0.2, 0.0], [math.nan, 0.2, 1.0]]]
    with pytest.raises(tessera.CurveError) as info:
        tessera.from_curves(curves, (1.0, 1.0, 1.0))
    assert info.value.index == 2
    assert "curve 2" in str(info.value) and "not finite" in str(info.value)


def test_curve_not_spanning_the_thickness() -> None:
    with pytest.raises(tessera.CurveError, match="does not span") as info:
        tessera.from_curves([line(0.2, 0.2), line(0.7, 0.7, t=0.5)], (1.0, 1.0, 1.0))
    assert info.value.index == 1


def test_curve_turning_back_in_z() -> None:
    bad = [[0.5, 0.5, 0.0], [0.5, 0.5, 0.6], [0.5, 0.5, 0.4], [0.5, 0.5, 1.0]]
    with pytest.raises(tessera.CurveError, match="turns back") as info:
        tessera.from_curves([line(0.1, 0.1), bad], (1.0, 1.0, 1.0))
    assert info.value.index == 1


def test_curve_of_the_wrong_shape() -> None:
    with pytest.raises(tessera.CurveError, match="shape") as info:
        tessera.from_curves([line(0.1, 0.1), [[0.5, 0.5], [0.5, 0.5]]], (1.0, 1.0, 1.0))
    assert info.value.index == 1
    with pytest.raises(tessera.CurveError):
        tessera.from_curves([line(0.1, 0.1), "abc"], (1.0, 1.0, 1.0))


def test_coincident_curves_name_both_and_the_height() -> None:
    # Two lines crossing at z = 0.5.
    curves = [line(0.2, 0.5, 0.6), line(0.8, 0.5, -0.6), line(0.5, 0.1)]
    with pytest.raises(tessera.CoincidentSitesError) as info:
        tessera.from_curves(curves, (1.0, 1.0, 1.0))
    e = info.value
    assert {e.a, e.b} == {0, 1}
    assert math.isclose(e.z, 0.5, abs_tol=1e-6)
    assert isinstance(e, tessera.InputError)


def test_coincident_across_the_periodic_border() -> None:
    with pytest.raises(tessera.CoincidentSitesError):
        tessera.from_curves([line(0.0, 0.5), line(1.0, 0.5), line(0.5, 0.1)], (1.0, 1.0, 1.0))


@pytest.mark.parametrize("domain", [(0.0, 1.0, 1.0), (1.0, -1.0, 1.0), (1.0, 1.0, math.nan)])
def test_bad_domain(domain: tuple[float, float, float]) -> None:
    with pytest.raises(tessera.InputError, match="domain"):
        tessera.from_curves([line(0.2, 0.2)], domain)


def test_bad_options() -> None:
    curves = [line(0.2, 0.2), line(0.7, 0.7)]
    with pytest.raises(tessera.InputError, match="interpolation"):
        tessera.from_curves(curves, (1.0, 1.0, 1.0), interpolation="cubic")  # type: ignore[arg-type]
    with pytest.raises(tessera.InputError, match="tolerance"):
        tessera.from_curves(curves, (1.0, 1.0, 1.0), tolerance=-1.0)
    with pytest.raises(tessera.InputError, match="layers"):
        tessera.from_curves(curves, (1.0, 1.0, 1.0), layers=0)
    with pytest.raises(tessera.InputError, match="threads"):
        tessera.generate("hex-quad-hex", threads=0)
    with pytest.raises(tessera.InputError, match="grid"):
        tessera.generate("hex-quad-hex", (0, 2))
    with pytest.raises(tessera.InputError, match="grid"):
        tessera.generate("hex-quad-hex", (-1, 2))
    with pytest.raises(tessera.InputError, match="progress"):
        tessera.generate("hex-quad-hex", progress=3)  # type: ignore[arg-type]
    with pytest.raises(tessera.TesseraError, match="empty"):
        tessera.from_curves([], (1.0, 1.0, 1.0))


def test_budget_error_keeps_the_grid(hqh: tessera.Assembly) -> None:
    a = tessera.generate("hex-quad-hex", (2, 2))
    with pytest.raises(tessera.BudgetError) as info:
        a.set_grid(5000, 5000)
    assert info.value.requested > info.value.limit
    assert "5000x5000" in str(info.value)
    assert a.grid == (2, 2)
    with pytest.raises(tessera.BudgetError):
        tessera.generate("hex-quad-hex", (5000, 5000))


def test_sites_schema_errors_carry_the_json_path(tmp_path: Path) -> None:
    text = '{"domain": {"size": [1, 1, 1]}, "curves": [{"points": [[0, 0, 0], [0, 0, "x"]]}]}'
    with pytest.raises(tessera.InputError, match=r"curves\[0\]\.points\[1\]\[2\]"):
        tessera.from_sites(text)
    path = tmp_path / "bad.json"
    path.write_text(text)
    with pytest.raises(tessera.InputError, match="bad.json"):
        tessera.from_sites(path)
    with pytest.raises(tessera.InputError, match="cannot read"):
        tessera.from_sites(str(tmp_path / "missing.json"))
    with pytest.raises(tessera.InputError):
        tessera.from_sites(42)  # type: ignore[arg-type]


def test_export_into_a_missing_directory_leaves_no_file(hqh: tessera.Assembly, tmp_path: Path) -> None:
    target = tmp_path / "missing" / "tiles.obj"
    with pytest.raises(tessera.WriteError) as info:
        hqh.export(target)
    assert isinstance(info.value, OSError)
    assert info.value.filename == str(target)
    assert str(target) in str(info.value)
    assert not target.exists() and not target.parent.exists()


def test_export_over_a_directory_leaves_no_temporary(hqh: tessera.Assembly, tmp_path: Path) -> None:
    target = tmp_path / "taken.stl"
    target.mkdir()
    with pytest.raises(tessera.WriteError) as info:
        hqh.export(target)
    assert info.value.errno is not None
    assert os.listdir(tmp_path) == ["taken.stl"] and target.is_dir()


def test_export_keeps_an_existing_file_when_it_fails(hqh: tessera.Assembly, tmp_path: Path) -> None:
    target = tmp_path / "tiles.obj"
    target.write_text("previous")
    with pytest.raises(tessera.InputError, match="clearance"):
        hqh.export(target, clearance=-0.1)
    with pytest.raises(tessera.InputError, match="clearance"):
        hqh.export(target, clearance=10.0)
    assert target.read_text() == "previous"
    assert sorted(os.listdir(tmp_path)) == ["tiles.obj"]


def test_unknown_export_format(hqh: tessera.Assembly, tmp_path: Path) -> None:
    with pytest.raises(tessera.FormatError, match=".obj"):
        hqh.export(tmp_path / "tiles.step")
    assert os.listdir(tmp_path) == []


def test_curve_arrays_accept_lists_and_numpy() -> None:
    curves = [np.array(line(0.25, 0.25)), line(0.75, 0.75), tuple(map(tuple, line(0.25, 0.75)))]
    a = tessera.from_curves(curves, (1.0, 1.0, 1.0))
    assert len(a) == 3
