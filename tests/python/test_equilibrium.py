"""`Assembly.equilibrium` and `tessera.Blocks`: rigid-block equilibrium with friction from
Python (the CLI's `tessera equilibrium`), on generated tiles and on a user's OBJ blocks, with
its named errors. The ramp cases are checked against the analytic answer (a block slides when
tan(theta) > mu), computed here, not by the kernel."""

import json
import math
from pathlib import Path

import pytest

import tessera


@pytest.fixture(scope="module")
def hqh3() -> tessera.Assembly:
    a = tessera.generate("hex-quad-hex")
    a.set_grid(3, 3)
    return a


def ramp_obj(path: Path, theta_degrees: float, broken: bool = False) -> Path:
    """A fixed wedge (its top falling at theta towards +x) and a unit cube on it, as OBJ."""
    t = math.radians(theta_degrees)
    h = 6.0 * math.tan(t)
    down = (math.cos(t), -math.sin(t))
    up = (math.sin(t), math.cos(t))
    b0 = (2.0 * down[0], h + 2.0 * down[1])
    cube = [
        b0,
        (b0[0] + down[0], b0[1] + down[1]),
        (b0[0] + down[0] + up[0], b0[1] + down[1] + up[1]),
        (b0[0] + up[0], b0[1] + up[1]),
    ]
    lines = []
    count = 0

    def prism(name: str, section: list[tuple[float, float]]) -> None:
        nonlocal count
        n = len(section)
        lines.append(f"o {name}")
        for y in (0.0, 1.0):
            for x, z in section:
                lines.append(f"v {x:.9f} {y} {z:.9f}")
        v = lambda k: count + k + 1  # noqa: E731
        lines.append("f " + " ".join(str(v(k)) for k in range(n)))
        if not (broken and name == "block"):
            lines.append("f " + " ".join(str(v(n + k)) for k in reversed(range(n))))
        for i in range(n):
            j = (i + 1) % n
            lines.append(f"f {v(j)} {v(i)} {v(n + i)} {v(n + j)}")
        count += 2 * n

    prism("ramp", [(0.0, 0.0), (6.0, 0.0), (0.0, h)])
    prism("block", cube)
    path.write_text("\n".join(lines) + "\n")
    return path


def test_generated_tiles_stand_and_report_forces(hqh3: tessera.Assembly) -> None:
    result = hqh3.equilibrium()
    assert result.stands
    assert result.load_factor is None and result.load_factor_kind == "no_load"
    assert result.state == "self-weight and loads"
    assert len(result.free) == 16 and len(result.fixed) == 128
    contact = max(result.contacts, key=lambda c: c["normal_force"])
    assert {"a", "b", "normal", "force", "normal_force", "shear_force", "eccentricity", "friction_use"} <= set(contact)
    assert contact["shear_force"] <= 0.6 * contact["normal_force"] * (1 + 1e-6)
    report = json.loads(result.to_json())
    assert report["stands"] is True and report["solver"][0]["status"] == "Solved"
    assert "stands: true" in result.summary()


def test_a_load_gets_a_load_factor_and_progress_is_reported(hqh3: tessera.Assembly) -> None:
    seen: list[float] = []
    centre = hqh3.equilibrium().free[0]
    result = hqh3.equilibrium(loads=[(centre, (0.0, 0.0, -1.0))], lateral=0.05, progress=seen.append, threads=2)
    assert result.load_factor_kind in ("finite", "unbounded")
    if result.load_factor_kind == "finite":
        assert result.load_factor > 0
    assert seen and seen[-1] == 1.0


@pytest.mark.parametrize("theta,mu", [(25.0, 0.6), (35.0, 0.6), (20.0, 0.3), (15.0, 0.3)])
def test_a_cube_on_an_obj_ramp_slides_when_tan_theta_exceeds_mu(tmp_path: Path, theta: float, mu: float) -> None:
    blocks = tessera.Blocks.from_obj(ramp_obj(tmp_path / "ramp.obj", theta))
    assert blocks.names == ["ramp", "block"]
    assert blocks.contact_count == 1
    assert blocks.volumes[1] == pytest.approx(1.0)
    result = blocks.equilibrium(fixed=["ramp"], friction=mu)
    assert result.stands == (math.tan(math.radians(theta)) <= mu)
    if result.stands:
        (c,) = result.contacts
        assert c["normal_force"] == pytest.approx(9.81 * math.cos(math.radians(theta)), rel=1e-6)
    else:
        assert result.mechanism and result.mechanism[0].tile == "block"
    # The same blocks through the interlocking analysis: a cube on a ramp is not locked.
    assert not blocks.interlock(fixed=["ramp"]).interlocked


def test_bad_input_is_named(tmp_path: Path, hqh3: tessera.Assembly) -> None:
    with pytest.raises(tessera.LoadError, match="friction"):
        hqh3.equilibrium(friction=-0.5)
    with pytest.raises(tessera.LoadError, match="density"):
        hqh3.equilibrium(density=-1.0)
    with pytest.raises(tessera.UnknownTileError) as info:
        hqh3.equilibrium(loads=[("nope", (0, 0, -1))])
    assert info.value.name == "nope"
    with pytest.raises(tessera.LoadError, match="fixed"):
        hqh3.equilibrium(loads=[("tile_0_0_0", (0, 0, -1))])
    with pytest.raises(tessera.InputError):
        hqh3.equilibrium(loads=[("tile_0_1_1", (0, 0))])
    with pytest.raises(tessera.MeshError) as mesh:
        tessera.Blocks.from_obj(ramp_obj(tmp_path / "open.obj", 20.0, broken=True))
    assert mesh.value.block == "block"
    blocks = tessera.Blocks.from_obj(ramp_obj(tmp_path / "ok.obj", 20.0))
    with pytest.raises(tessera.NoFixedTileError):
        blocks.equilibrium(fixed="ring")


def test_cancel_stops_the_analysis(hqh3: tessera.Assembly) -> None:
    token = tessera.CancelToken()
    token.cancel()
    with pytest.raises(tessera.CancelledError):
        hqh3.equilibrium(cancel=token)


def test_the_readme_table_is_what_the_script_computes() -> None:
    """README.md's table of structural verdicts is the output of scripts/equilibrium_table.py."""
    import importlib.util

    root = Path(__file__).resolve().parents[2]
    spec = importlib.util.spec_from_file_location("equilibrium_table", root / "scripts" / "equilibrium_table.py")
    assert spec and spec.loader
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    readme = (root / "README.md").read_text().splitlines()
    for line in module.table(module.PRESETS):
        assert line in readme, f"README.md lacks the row: {line}"
