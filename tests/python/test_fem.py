"""`tessera.fem`: elastic analysis with contact, real gmsh and real CalculiX (`ccx`).

The oracles are analytic, computed here: a block pressed onto a rigid one (reaction
E A delta / L with nu = 0), an Euler-Bernoulli cantilever (tip deflection P L^3 / 3 E I at
L/h = 10), and convergence under mesh refinement. The kernel's patches are checked against
the blocks' own geometry."""

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import tessera

from tessera import fem


def box(name, lo, hi):
    (x0, y0, z0), (x1, y1, z1) = lo, hi
    v = [(x0, y0, z0), (x1, y0, z0), (x1, y1, z0), (x0, y1, z0), (x0, y0, z1), (x1, y0, z1), (x1, y1, z1), (x0, y1, z1)]
    quads = [(0, 3, 2, 1), (4, 5, 6, 7), (0, 1, 5, 4), (1, 2, 6, 5), (2, 3, 7, 6), (3, 0, 4, 7)]
    return name, v, quads


def write_obj(path: Path, boxes) -> Path:
    out, base = [], 1
    for name, v, quads in boxes:
        out.append(f"o {name}")
        out += [f"v {x!r} {y!r} {z!r}" for x, y, z in v]
        out += ["f " + " ".join(str(base + i) for i in q) for q in quads]
        base += len(v)
    path.write_text("\n".join(out) + "\n")
    return path


@pytest.fixture(scope="module")
def cubes(tmp_path_factory) -> Path:
    """A unit cube `top` resting on a unit cube `bottom`."""
    d = tmp_path_factory.mktemp("cubes")
    return write_obj(d / "cubes.obj", [box("bottom", (0, 0, 0), (1, 1, 1)), box("top", (0, 0, 1), (1, 1, 2))])


@pytest.fixture(scope="module")
def cantilever(tmp_path_factory) -> Path:
    """A 1 x 1 x 10 column `beam` standing on a wider block `base`."""
    d = tmp_path_factory.mktemp("cantilever")
    return write_obj(d / "cantilever.obj", [box("base", (-1, -1, -1), (2, 2, 0)), box("beam", (0, 0, 0), (1, 1, 10))])


def test_patches_follow_faces_and_contacts(cubes):
    blocks = tessera.Blocks.from_obj(cubes)
    surfaces = blocks.surfaces(fixed=["bottom"])
    assert [s["name"] for s in surfaces] == ["bottom", "top"]
    assert [s["fixed"] for s in surfaces] == [True, False]
    top = surfaces[1]
    # Six faces of a cube meet at right angles: six patches, one touching `bottom`.
    assert len(top["patches"]) == 6
    touching = [p for p in top["patches"] if p["partners"]]
    assert len(touching) == 1 and touching[0]["partners"] == [0]
    assert touching[0]["centroid"][2] == pytest.approx(1.0) and touching[0]["normal"][2] == pytest.approx(-1.0)
    tops = [p for p in top["patches"] if p["top"]]
    assert len(tops) == 1 and tops[0]["centroid"][2] == pytest.approx(2.0)
    assert sum(p["area"] for p in top["patches"]) == pytest.approx(6.0)
    # Every triangle's patch agrees with its own normal.
    v, t, patch = top["vertices"], top["triangles"], top["patch"]
    for k, p in enumerate(top["patches"]):
        tri = t[patch == k]
        n = np.cross(v[tri[:, 1]] - v[tri[:, 0]], v[tri[:, 2]] - v[tri[:, 0]])
        n /= np.linalg.norm(n, axis=1)[:, None]
        assert np.allclose(n, p["normal"])


def test_assembly_patches_name_grid_neighbours():
    a = tessera.generate("hex-quad-hex")
    a.set_grid(3, 3)
    surfaces = a.surfaces(fixed="ring")
    names = a.instance_names()
    assert [s["name"] for s in surfaces] == names
    free = [s for s in surfaces if not s["fixed"]]
    assert len(free) == len(a)  # the central cell
    for s in surfaces:
        for p in s["patches"]:
            for j in p["partners"]:
                # Symmetric: the partner has a patch touching this block.
                assert any(names.index(s["name"]) in q["partners"] for q in surfaces[j]["patches"])
        # Exactly one top face, at the domain's thickness.
        tops = [p for p in s["patches"] if p["top"]]
        assert len(tops) == 1 and tops[0]["centroid"][2] == pytest.approx(a.domain[2])


def test_cube_pressed_on_rigid_cube_gives_e_a_delta_over_l(cubes):
    E, delta = 1000.0, 1e-3
    result = fem.analyse(
        tessera.Blocks.from_obj(cubes),
        fixed=["bottom"],
        load=fem.Load("top", displacement=(0.0, 0.0, -delta)),
        friction=0.0,
        material=fem.Material("test", E, 0.0),
        size=0.5,
    )
    expected = E * 1.0 * delta / 1.0
    assert result.converged
    assert -result.reaction[2] == pytest.approx(expected, rel=0.03)
    assert abs(result.reaction[0]) < 1e-6 and abs(result.reaction[1]) < 1e-6
    (top,) = result.tiles
    # Uniaxial stress E delta / L everywhere (nu = 0): von Mises equals it.
    assert top.mean_von_mises == pytest.approx(expected, rel=0.03)
    assert top.max_displacement == pytest.approx(delta, rel=1e-6)
    assert top.contact["closed"] == top.contact["slave_nodes"] > 0
    assert top.contact["max_pressure"] == pytest.approx(expected, rel=0.03)
    # Equilibrium: the contact's resultant balances the reaction of the push.
    (contact,) = top.contacts
    assert contact["with"] == "bottom"
    assert np.allclose(np.add(contact["force"], result.reaction), 0.0, atol=1e-3 * expected)


def test_reaction_converges_under_refinement(cubes):
    def reaction(h):
        r = fem.analyse(
            tessera.Blocks.from_obj(cubes),
            fixed=["bottom"],
            load=fem.Load("top", displacement=(0.0, 0.0, -1e-3)),
            friction=0.0,
            material=fem.Material("test", 1000.0, 0.3),
            size=h,
        )
        return r.reaction[2], r.elements

    (coarse, n1), (fine, n2) = reaction(0.25), reaction(0.125)
    assert n2 > 2 * n1
    assert abs(fine - coarse) < 0.05 * abs(fine)


def test_cantilever_matches_euler_bernoulli(cantilever):
    E, P, L = 1000.0, 0.01, 10.0
    result = fem.analyse(
        tessera.Blocks.from_obj(cantilever),
        fixed=["base"],
        load=fem.Load("beam", force=(P, 0.0, 0.0)),
        tied=True,
        material=fem.Material("test", E, 0.3),
        size=0.5,
    )
    inertia = 1.0**4 / 12.0
    expected = P * L**3 / (3.0 * E * inertia)
    tip = result.points[:, 2] > L - 1e-9
    assert tip.sum() > 4
    assert result.displacement[tip, 0].mean() == pytest.approx(expected, rel=0.05)
    # Root bending stress M c / I = P L (h/2) / I, the largest: within the mesh's reach.
    root = P * L * 0.5 / inertia
    assert 0.5 * root < result.max_von_mises < 2.0 * root


def test_same_input_same_output(cubes):
    def run():
        return fem.analyse(
            tessera.Blocks.from_obj(cubes),
            fixed=["bottom"],
            load=fem.Load("top", displacement=(0.0, 0.0, -1e-3)),
            friction=0.3,
            size=0.5,
            threads=1,
        ).to_dict()

    a, b = run(), run()
    for d in (a, b):
        d["solver"].pop("seconds")
        d.pop("mesh_seconds")
    assert a == b


def test_errors_name_the_problem(cubes, monkeypatch):
    blocks = tessera.Blocks.from_obj(cubes)
    with pytest.raises(tessera.LoadError, match="fixed"):
        fem.analyse(blocks, fixed=["bottom"], load=fem.Load("bottom", displacement=(0, 0, -1e-3)))
    with pytest.raises(tessera.UnknownTileError, match="nope"):
        fem.analyse(blocks, fixed=["bottom"], load=fem.Load("nope", displacement=(0, 0, -1e-3)))
    with pytest.raises(tessera.LoadError, match="not both"):
        fem.Load("top", displacement=(0, 0, 1), force=(0, 0, 1))
    with pytest.raises(tessera.InputError, match="unknown material"):
        fem.analyse(blocks, fixed=["bottom"], load=fem.Load("top", force=(0, 0, -1)), material="cheese")
    with pytest.raises(tessera.InputError, match="Poisson"):
        fem.Material("bad", 1.0, 0.5)
    with pytest.raises(tessera.InputError, match="size"):
        fem.analyse(blocks, fixed=["bottom"], load=fem.Load("top", force=(0, 0, -1)), size=-1.0)
    monkeypatch.setenv("PATH", "/nonexistent")
    monkeypatch.delenv("TESSERA_CCX", raising=False)
    with pytest.raises(fem.SolverMissingError, match="calculix-ccx"):
        fem.analyse(blocks, fixed=["bottom"], load=fem.Load("top", force=(0, 0, -1)))
    monkeypatch.setenv("TESSERA_CCX", "/nonexistent/ccx")
    with pytest.raises(fem.SolverMissingError, match="TESSERA_CCX=/nonexistent/ccx"):
        fem.analyse(blocks, fixed=["bottom"], load=fem.Load("top", force=(0, 0, -1)))


def test_solver_failure_quotes_calculix(cubes):
    # Nothing holds the top cube sideways: frictionless, a force with a horizontal part.
    with pytest.raises(fem.SolverError, match="CalculiX") as info:
        fem.analyse(
            tessera.Blocks.from_obj(cubes),
            fixed=["bottom"],
            load=fem.Load("top", force=(1.0, 0.0, -1.0)),
            friction=0.0,
            size=1.0,
        )
    # CalculiX's files are kept for the user, and named: they exist (then this test tidies up).
    kept = Path(str(info.value).rsplit("files are in ", 1)[1].rstrip(")"))
    assert (kept / "job.inp").exists()
    import shutil

    shutil.rmtree(kept)


def test_cli_report_and_vtu(cubes, tmp_path):
    report, vtu = tmp_path / "r.json", tmp_path / "out.vtu"
    run = subprocess.run(
        [sys.executable, "-m", "tessera.fem", "--mesh", str(cubes), "--fixed", "bottom",
         "--displace", "top:0,0,-0.001", "--friction", "0", "--material", "1000,0", "--size", "0.5",
         "--report", str(report), "--vtu", str(vtu)],
        capture_output=True, text=True,
    )
    assert run.returncode == 0, run.stderr
    data = json.loads(report.read_text())
    assert set(data) >= {"converged", "reaction", "max_von_mises", "tiles", "nodes", "elements", "solver"}
    assert data["converged"] is True
    assert -data["reaction"][2] == pytest.approx(1.0, rel=0.03)
    assert data["solver"]["name"] == "CalculiX" and data["solver"]["version"].startswith("2.")
    assert [t["name"] for t in data["tiles"]] == ["top"]
    import meshio

    mesh = meshio.read(vtu)
    assert mesh.cells[0].type == "tetra10" and len(mesh.points) == data["nodes"]
    # The fixed block is rigid (no strain): the largest von Mises stress is the free tile's.
    assert np.max(mesh.point_data["von_mises"]) == pytest.approx(data["max_von_mises"], rel=1e-12)
    bad = subprocess.run(
        [sys.executable, "-m", "tessera.fem", "--mesh", str(cubes), "--fixed", "bottom", "--displace", "top:0,0"],
        capture_output=True, text=True,
    )
    assert bad.returncode == 2 and "--displace" in bad.stderr
    assert oct(report.stat().st_mode & 0o777) != oct(0o600)  # a plain file's mode, not mkstemp's


@pytest.fixture(scope="module")
def pqp_pair():
    """pent-quad-pent 3x3, the middle tile pushed up, its frame held: frictionless and tied."""
    a = tessera.generate("pent-quad-pent", (3, 3))
    delta = 1e-3 * a.domain[2]

    def run(tied):
        return fem.analyse(
            a, fixed="others", load=fem.Load("centre", displacement=(0.0, 0.0, delta)), friction=0.0, tied=tied
        )

    return delta, run(False), run(True)


def test_an_interlocked_tile_is_held_by_its_frame(pqp_pair):
    delta, contact, bonded = pqp_pair
    (tile,) = contact.tiles
    assert tile.name == contact.loaded == "tile_0_1_1"  # the middle of the 3x3 grid
    # Newton: the contacts' forces balance the push (CalculiX's own integrals).
    total = np.sum([c["force"] for c in tile.contacts], axis=0)
    assert np.allclose(total, -np.asarray(contact.reaction), atol=1e-6 * abs(contact.reaction[2]))
    # Pushed up, the frame holds it back: a positive stiffness, carried by several neighbours.
    assert contact.reaction[2] > 0
    assert sum(np.linalg.norm(c["force"]) > 0.05 * contact.reaction[2] for c in tile.contacts) >= 2
    assert 0 < tile.contact["closed"] < tile.contact["slave_nodes"]  # some faces open
    # Bonding adds constraints to frictionless contact: it can only be stiffer.
    assert bonded.reaction[2] > contact.reaction[2]
    # The same mesh both ways.
    assert bonded.nodes == contact.nodes and bonded.elements == contact.elements


@pytest.mark.parametrize("stage", ["meshing", "solving"])
def test_cancel_stops_gmsh_or_calculix_and_leaves_nothing(cubes, tmp_path, monkeypatch, stage):
    import threading

    monkeypatch.setenv("TMPDIR", str(tmp_path))
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", None)
    token = tessera.CancelToken()
    outcome = {}

    def job():
        try:
            fem.analyse(
                tessera.Blocks.from_obj(cubes),
                fixed=["bottom"],
                load=fem.Load("top", displacement=(0.0, 0.0, -1e-3)),
                size=0.1,  # long enough to be stopped midway
                cancel=token,
                progress=lambda msg: outcome.setdefault("stages", []).append(msg),
            )
            outcome["result"] = "finished"
        except BaseException as e:  # noqa: BLE001 - the test looks at what came out
            outcome["result"] = e

    thread = threading.Thread(target=job)
    thread.start()
    while thread.is_alive() and not any(m.startswith(stage) for m in outcome.get("stages", [])):
        thread.join(0.01)
    token.cancel()
    thread.join(60)
    assert not thread.is_alive()
    assert isinstance(outcome["result"], tessera.CancelledError), outcome["result"]
    assert stage in str(outcome["result"])
    assert list(tmp_path.iterdir()) == []  # no scratch folder left


def test_self_weight_is_carried_by_the_contact(cubes):
    # A cube resting on a rigid one under its own weight, friction holding it sideways: the
    # contact carries rho g V upward (no other load: a zero force on the top face).
    rho, g = 1e-3, 10.0
    result = fem.analyse(
        tessera.Blocks.from_obj(cubes),
        fixed=["bottom"],
        load=fem.Load("top", force=(0.0, 0.0, 0.0)),
        friction=0.5,
        material=fem.Material("test", 1000.0, 0.3, rho),
        self_weight=True,
        gravity=(0.0, 0.0, -g),
        size=0.5,
    )
    (tile,) = result.tiles
    (contact,) = tile.contacts
    assert contact["force"] == pytest.approx([0.0, 0.0, rho * g * 1.0], abs=1e-3 * rho * g)
    with pytest.raises(tessera.InputError, match="density"):
        fem.analyse(
            tessera.Blocks.from_obj(cubes),
            fixed=["bottom"],
            load=fem.Load("top", force=(0.0, 0.0, 0.0)),
            material=fem.Material("test", 1000.0, 0.3),
            self_weight=True,
        )


def test_cli_on_a_preset_grid(tmp_path):
    report = tmp_path / "r.json"
    run = subprocess.run(
        [sys.executable, "-m", "tessera.fem", "pent-quad-pent", "--grid", "3x3", "--fixed", "others",
         "--displace", "centre:0,0,0.001", "--friction", "0", "--report", str(report), "-q"],
        capture_output=True, text=True,
    )
    assert run.returncode == 0, run.stderr
    data = json.loads(report.read_text())
    assert [t["name"] for t in data["tiles"]] == ["tile_0_1_1"] and data["reaction"][2] > 0
    assert run.stderr == ""  # -q: no progress
    for args, message in [
        (["--mesh", "x.obj", "--displace", "a:0,0,1"], "--fixed"),
        (["pent-quad-pent", "--grid", "3by3", "--displace", "centre:0,0,1"], "--grid"),
        (["pent-quad-pent", "--set", "nx", "--displace", "centre:0,0,1"], "--set"),
        (["pent-quad-pent", "--displace", "centre:0,0,1", "--report", "r.txt"], ".json"),
    ]:
        bad = subprocess.run([sys.executable, "-m", "tessera.fem", *args], capture_output=True, text=True)
        assert bad.returncode in (1, 2) and message in bad.stderr, (args, bad.stderr)
