//! PLY, `binary_little_endian 1.0`: every mesh's vertices as doubles in one vertex element,
//! faces as `list uchar uint` with global indices plus an `int tile` (the mesh index), and a
//! `comment tile <i> <name>` header line per mesh; coordinates in millimetres (PLY has no
//! unit; the caller has scaled the meshes), said by a `comment units mm` line.

use std::io::{self, Write};

use super::{clean_name, Units};
use crate::job::Control;
use crate::tiles::Tile;

/// Write `meshes` as one binary PLY (validated by the caller: indices in range, at most
/// `u32::MAX` vertices and `i32::MAX` meshes).
pub(super) fn write(
    out: &mut dyn Write,
    meshes: &[(String, Tile)],
    units: Units,
    control: Control,
) -> io::Result<()> {
    let vertices: usize = meshes.iter().map(|(_, t)| t.vertices.len()).sum();
    let faces: usize = meshes.iter().map(|(_, t)| t.triangles.len()).sum();
    writeln!(out, "ply")?;
    writeln!(out, "format binary_little_endian 1.0")?;
    writeln!(out, "comment tessera")?;
    writeln!(out, "comment units mm (1 model unit = {} mm)", units.millimetres_per_unit())?;
    for (index, (name, _)) in meshes.iter().enumerate() {
        writeln!(out, "comment tile {index} {}", clean_name(name, index))?;
    }
    writeln!(out, "element vertex {vertices}")?;
    for axis in ["x", "y", "z"] {
        writeln!(out, "property double {axis}")?;
    }
    writeln!(out, "element face {faces}")?;
    writeln!(out, "property list uchar uint vertex_indices")?;
    writeln!(out, "property int tile")?;
    writeln!(out, "end_header")?;

    let range = |what: &str| io::Error::new(io::ErrorKind::InvalidInput, format!("{what} out of PLY range"));
    let n = meshes.len() as f64;
    for (index, (_, tile)) in meshes.iter().enumerate() {
        control.report(0.5 * index as f64 / n);
        for v in &tile.vertices {
            for x in v.to_array() {
                out.write_all(&x.to_le_bytes())?;
            }
        }
    }
    let mut base: u32 = 0;
    let mut record = [0u8; 17];
    record[0] = 3;
    for (index, (_, tile)) in meshes.iter().enumerate() {
        control.report(0.5 + 0.5 * index as f64 / n);
        let id = i32::try_from(index).map_err(|_| range("mesh index"))?;
        record[13..17].copy_from_slice(&id.to_le_bytes());
        for t in &tile.triangles {
            for (k, &i) in t.iter().enumerate() {
                let global = base.checked_add(i).ok_or_else(|| range("vertex index"))?;
                record[1 + 4 * k..5 + 4 * k].copy_from_slice(&global.to_le_bytes());
            }
            out.write_all(&record)?;
        }
        let count = u32::try_from(tile.vertices.len()).map_err(|_| range("vertex count"))?;
        base = base.checked_add(count).ok_or_else(|| range("vertex count"))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use glam::DVec3;

    use crate::export::fixtures::cube_and_box;
    use crate::export::write_meshes;

    #[test]
    fn ply_header_and_binary_body_round_trip() {
        let dir = tempfile::tempdir().expect("temp dir");
        let path = dir.path().join("tiles.ply");
        let mut meshes = cube_and_box();
        meshes[1].1 = meshes[1].1.translated(DVec3::new(0.1, 1.0 / 3.0, -2.5e-8));
        write_meshes(&path, &meshes).expect("export succeeds");
        let bytes = std::fs::read(&path).expect("readable");

        let marker = b"end_header\n";
        let end =
            bytes.windows(marker.len()).position(|w| w == marker).expect("header terminator") + marker.len();
        let header = std::str::from_utf8(&bytes[..end]).expect("ASCII header");
        let nv: usize = meshes.iter().map(|(_, t)| t.vertices.len()).sum();
        let nf: usize = meshes.iter().map(|(_, t)| t.triangles.len()).sum();
        let expected = format!(
            "ply\nformat binary_little_endian 1.0\ncomment tessera\ncomment units mm (1 model unit = 1 mm)\n\
             comment tile 0 cube\n\
             comment tile 1 box\nelement vertex {nv}\nproperty double x\nproperty double y\n\
             property double z\nelement face {nf}\nproperty list uchar uint vertex_indices\n\
             property int tile\nend_header\n"
        );
        assert_eq!(header, expected);

        let body = &bytes[end..];
        assert_eq!(body.len(), 24 * nv + 17 * nf);
        let f64_at = |at: usize| f64::from_le_bytes(body[at..at + 8].try_into().expect("8 bytes"));
        let u32_at = |at: usize| u32::from_le_bytes(body[at..at + 4].try_into().expect("4 bytes"));
        let vertices: Vec<DVec3> =
            (0..nv).map(|i| DVec3::new(f64_at(24 * i), f64_at(24 * i + 8), f64_at(24 * i + 16))).collect();
        let expected_vertices: Vec<DVec3> =
            meshes.iter().flat_map(|(_, t)| t.vertices.iter().copied()).collect();
        assert_eq!(vertices, expected_vertices);

        let mut at = 24 * nv;
        let mut base = 0;
        for (index, (name, tile)) in meshes.iter().enumerate() {
            for t in &tile.triangles {
                assert_eq!(body[at], 3, "{name}");
                let face = [0, 1, 2].map(|k| u32_at(at + 1 + 4 * k));
                assert_eq!(face, t.map(|i| i + base), "{name}");
                let id = i32::from_le_bytes(body[at + 13..at + 17].try_into().expect("4 bytes"));
                assert_eq!(id as usize, index, "{name}");
                at += 17;
            }
            base += tile.vertices.len() as u32;
        }
        assert_eq!(at, body.len());
    }
}
