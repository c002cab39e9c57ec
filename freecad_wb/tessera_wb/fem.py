"""A native FreeCAD FEM analysis of a Tessera object: the loaded tile and the tiles that
touch it as Part solids (`<name>_FEMGeometry`), a `Fem::FemAnalysis` with the CalculiX
solver object, a solid material, a gmsh mesh object, a fixed constraint on the frame, a
displacement constraint on the loaded tile's top face and one contact constraint per pair of
faces the kernel says touch. The user meshes, runs and post-processes it in the FEM
workbench as any FreeCAD analysis.

Which tiles, which is loaded, which are held: `tessera.fem.select`, the decision the
Python pipeline (`python -m tessera.fem`) makes too; the contact faces come from the
kernel's patches (`Assembly.surfaces`), not from a search.
"""

from __future__ import annotations

import math

import FreeCAD as App
import numpy as np
import Part

from .solid import tile_solid

def _card(material) -> dict[str, str]:
    """A FreeCAD material card of a `tessera.fem.Material` (N, mm, MPa, t/mm^3)."""
    return {
        "Name": material.name.upper() if len(material.name) <= 3 else material.name.capitalize(),
        "YoungsModulus": f"{material.E} MPa",
        "PoissonRatio": f"{material.nu}",
        "Density": f"{material.rho * 1e12:g} kg/m^3",
    }


class FemSetupError(RuntimeError):
    """The analysis could not be set up (the message says why)."""


def make_analysis(
    obj,
    *,
    tile: str = "centre",
    displacement: float | None = None,
    fixed: str = "others",
    material: str = "pla",
    friction: float = 0.0,
    size: float | None = None,
):
    """Build the FEM analysis of Tessera object `obj` in its document and return it.

    `tile`: the loaded tile (an instance name, or "centre"); `displacement`: its top face's
    out-of-plane displacement (default 1e-3 of the thickness); `fixed`: "others", "ring",
    "boundary" (as `tessera.fem`); `size`: gmsh's largest element size (default a third of
    the loaded tile's smallest side). Nothing is added to the document when it fails."""
    from tessera import fem

    if material not in fem.MATERIALS:
        raise FemSetupError(f"unknown material {material!r}: one of {', '.join(fem.MATERIALS)}")
    if not (math.isfinite(friction) and friction >= 0):
        raise FemSetupError(f"friction {friction} must be 0 or above")
    doc = obj.Document
    assembly = obj.Proxy.assembly(obj)
    assembly.set_grid(int(obj.GridX), int(obj.GridY))
    surfaces, target, used = fem.select(assembly, tile, fixed)
    thickness = assembly.domain[2]
    if displacement is None:
        displacement = 1e-3 * thickness
    if size is None:
        size = fem.default_size([surfaces[target]])
    # The solids, one per used block, their faces following the kernel's patches.
    solids = []
    face_base = {}
    count = 0
    for i in used:
        s = surfaces[i]
        tags = np.asarray(s["patch"], dtype=np.int64)[:, None]
        solid = tile_solid(s["vertices"], s["triangles"], tags, i)
        solids.append(solid)
        face_base[i] = count
        count += len(solid.Faces)
    compound = Part.Compound(solids)

    def face_names(i: int, pred) -> list[str]:
        k0 = face_base[i]
        return [f"Face{k0 + k + 1}" for k, f in enumerate(solids[used.index(i)].Faces) if pred(f)]

    # Top face(s) of the loaded tile, contact face pairs toward each touching block.
    length = max(float(np.linalg.norm(np.ptp(np.asarray(surfaces[i]["vertices"]), axis=0))) for i in used)
    tol = 1e-6 * length

    def same_place(a, b) -> bool:
        return (a.CenterOfMass - b.CenterOfMass).Length <= tol and abs(a.Area - b.Area) <= tol * length

    def solid_of(i):
        return solids[used.index(i)]

    top_faces = []
    for k, f in enumerate(solid_of(target).Faces):
        p = _patch_by_centre(surfaces[target], f)
        if p is not None and p["top"]:
            top_faces.append(f"Face{face_base[target] + k + 1}")
    if not top_faces:
        raise FemSetupError(f"the top face of {surfaces[target]['name']} was not found among its faces")
    pairs = []
    free = [i for i in used if not surfaces[i]["fixed"]]
    for i in free:
        for k, fa in enumerate(solid_of(i).Faces):
            p = _patch_by_centre(surfaces[i], fa)
            if p is None:
                continue
            for j in p["partners"]:
                if j not in used or (j in free and j < i):
                    continue
                for m, fb in enumerate(solid_of(j).Faces):
                    if same_place(fa, fb):
                        pairs.append((f"Face{face_base[i] + k + 1}", f"Face{face_base[j] + m + 1}"))
                        break
    if not pairs:
        raise FemSetupError("no contact faces between the loaded tile and its neighbours were found")

    import ObjectsFem

    card = _card(fem.MATERIALS[material])
    young = fem.MATERIALS[material].E
    made = []
    try:
        geometry = doc.addObject("Part::Feature", f"{obj.Name}_FEMGeometry")
        made.append(geometry)
        geometry.Shape = compound
        geometry.Placement = obj.Placement  # where the user put the Tessera object
        geometry.Label = f"{obj.Label} FEM geometry"
        analysis = ObjectsFem.makeAnalysis(doc, f"{obj.Name}_FEM")
        made.append(analysis)
        analysis.Label = f"{obj.Label} FEM"
        solver = ObjectsFem.makeSolverCalculixCcxTools(doc)
        made.append(solver)
        solver.AnalysisType = "static"
        solver.GeometricalNonlinearity = "linear"
        analysis.addObject(solver)
        mat = ObjectsFem.makeMaterialSolid(doc, "TesseraMaterial")
        made.append(mat)
        mat.Material = card
        analysis.addObject(mat)
        mesh = ObjectsFem.makeMeshGmsh(doc, f"{obj.Name}_FEMMesh")
        made.append(mesh)
        mesh.Part = geometry
        mesh.CharacteristicLengthMax = size
        mesh.ElementOrder = "2nd"
        analysis.addObject(mesh)
        fixed_faces = []
        for i in used:
            if surfaces[i]["fixed"]:
                fixed_faces += face_names(i, lambda f: True)
        con = ObjectsFem.makeConstraintFixed(doc, "TesseraFrame")
        made.append(con)
        con.References = [(geometry, tuple(fixed_faces))]
        analysis.addObject(con)
        disp = ObjectsFem.makeConstraintDisplacement(doc, "TesseraPush")
        made.append(disp)
        disp.References = [(geometry, tuple(top_faces))]
        # Out of the assembly's plane: its own z, however the object is turned.
        push = obj.Placement.Rotation.multVec(App.Vector(0.0, 0.0, displacement))
        for axis, value in zip("xyz", (push.x, push.y, push.z)):
            setattr(disp, f"{axis}Free", False)
            setattr(disp, f"{axis}Fix", False)
            setattr(disp, f"{axis}Displacement", value)
        analysis.addObject(disp)
        # The penalty of tessera.fem (MPa per mm).
        slope = fem.PENALTY * young / length
        for n, (slave, master) in enumerate(pairs):
            c = ObjectsFem.makeConstraintContact(doc, f"TesseraContact{n:03d}")
            made.append(c)
            c.References = [(geometry, slave), (geometry, master)]
            c.Slope = slope
            c.Friction = friction
            analysis.addObject(c)
        doc.recompute()
    except Exception:
        for o in reversed(made):
            try:
                doc.removeObject(o.Name)
            except Exception:  # noqa: BLE001 - best effort: leave the document as it was
                pass
        raise
    analysis.addProperty("App::PropertyString", "TesseraLoadedTile", "Tessera", "The pushed tile")
    analysis.TesseraLoadedTile = surfaces[target]["name"]
    return analysis


def _patch_by_centre(surface: dict, face) -> dict | None:
    """The kernel patch containing the centre of `face` (a face of the block's solid made
    from the kernel's triangles, so it lies on exactly one patch)."""
    c = np.array(face.CenterOfMass)
    v = np.asarray(surface["vertices"])
    t = np.asarray(surface["triangles"], dtype=np.int64)
    patch = np.asarray(surface["patch"])
    a, b, cc = v[t[:, 0]], v[t[:, 1]], v[t[:, 2]]
    # Distance of the centre to each triangle's plane and whether it projects inside.
    n = np.cross(b - a, cc - a)
    area2 = np.linalg.norm(n, axis=1)
    ok = area2 > 0
    n[ok] /= area2[ok][:, None]
    d = np.abs(np.einsum("ij,ij->i", c - a, n))
    best = None
    for k in np.argsort(d)[:64]:
        if not ok[k]:
            continue
        p = c - d[k] * n[k] * np.sign(np.dot(c - a[k], n[k]))
        w = _barycentric(p, a[k], b[k], cc[k])
        if min(w) >= -1e-6:
            best = int(patch[k])
            break
    if best is None:
        return None
    return surface["patches"][best]


def _barycentric(p, a, b, c):
    v0, v1, v2 = b - a, c - a, p - a
    d00, d01, d11 = v0 @ v0, v0 @ v1, v1 @ v1
    d20, d21 = v2 @ v0, v2 @ v1
    den = d00 * d11 - d01 * d01
    v = (d11 * d20 - d01 * d21) / den
    w = (d00 * d21 - d01 * d20) / den
    return (1.0 - v - w, v, w)
