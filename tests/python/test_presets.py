"""Every preset of the kernel's registry, whatever it holds: its description, and an
assembly from its defaults that passes the invariants."""

import math

import pytest

import tessera

PRESETS = tessera.presets()


def test_registry_is_not_empty_and_names_are_unique() -> None:
    names = [p.name for p in PRESETS]
    assert names and len(names) == len(set(names))
    assert [p.name for p in tessera.presets()] == names


@pytest.mark.parametrize("spec", PRESETS, ids=lambda s: s.name)
def test_preset_description(spec: tessera.PresetSpec) -> None:
    assert spec.description and isinstance(spec.tiling, bool)
    keys = [p.key for p in spec.params]
    assert len(keys) == len(set(keys))
    assert spec.engine in ("loft", "gat")
    if spec.engine == "loft":
        assert "tolerance" in keys and "layers" in keys
    else:
        assert "tolerance" not in keys and "layers" not in keys
    for p in spec.params:
        assert p.min <= p.default <= p.max
        assert isinstance(p.integer, bool) and p.doc
        assert not p.integer or float(p.default).is_integer()
        assert p.step in ((1.0, 2.0) if p.integer else (0.0,))
        if p.step == 2.0:  # an even count: the kernel refuses the odd value next to the default
            with pytest.raises(tessera.ParameterError, match="even"):
                tessera.generate(spec.name, (1, 1), **{p.key: p.default + 1})
        assert spec.param(p.key).default == p.default
    d = spec.to_dict()
    assert d["name"] == spec.name and len(d["params"]) == len(keys)
    assert set(d["params"][0]) == {"key", "default", "min", "max", "integer", "step", "doc"}
    assert d["engine"] == spec.engine
    assert spec.defaults() == {p.key: p.default for p in spec.params}
    assert tessera.preset(spec.name).name == spec.name


@pytest.mark.parametrize("spec", PRESETS, ids=lambda s: s.name)
def test_preset_builds_a_valid_assembly(spec: tessera.PresetSpec) -> None:
    # Lofts: the fewest initial layers, so every preset stays fast.
    small = {"layers": 2} if spec.engine == "loft" else {}
    a = tessera.generate(spec.name, (2, 1), **small)
    report = a.report()
    assert report["valid"], report
    assert a.tiling == spec.tiling == report["tiling"]
    assert a.recipe is not None and a.recipe["preset"] == spec.name
    assert set(a.recipe["params"]) == {p.key for p in spec.params}
    assert all(a.recipe["params"][k] == v for k, v in small.items())
    assert all(t.check().valid or not spec.tiling for t in a.tiles)
    w, h, t = a.domain
    volume = sum(tile.volume for tile in a.tiles)
    if spec.tiling:
        assert math.isclose(volume, w * h * t, rel_tol=1e-9)
    else:
        assert 0 < volume < w * h * t
    assert len(a.instances()) == 2 * len(a)


@pytest.mark.parametrize("spec", PRESETS, ids=lambda s: s.name)
def test_out_of_range_parameter_is_named(spec: tessera.PresetSpec) -> None:
    p = spec.params[0]
    with pytest.raises(tessera.ParameterError) as info:
        tessera.generate(spec.name, **{p.key: p.max + 1})
    assert info.value.key == p.key and info.value.preset == spec.name
    assert p.key in str(info.value)


def test_integer_parameter_must_be_whole() -> None:
    spec = next(s for s in PRESETS if any(p.integer and p.key != "layers" for p in s.params))
    p = next(p for p in spec.params if p.integer and p.key != "layers")
    with pytest.raises(tessera.ParameterError) as info:
        tessera.generate(spec.name, **{p.key: p.default + 0.5})
    assert info.value.key == p.key
