//! Binary STL: an 80-byte header, the triangle count, then per triangle the f32 unit normal,
//! three f32 vertices and a zero attribute word, little endian; every mesh in one soup, in
//! millimetres (STL has no unit; the caller has scaled the meshes).

use std::io::{self, Write};

use super::Units;
use crate::job::Control;
use crate::tiles::Tile;

/// The header; it must not begin with `solid`, which readers take for ASCII STL.
const HEADER: &str = "tessera binary STL, millimetres";

/// Bytes per triangle record: 12 f32 and one u16.
const RECORD: usize = 50;

/// Write `meshes` as one binary STL (validated by the caller: indices in range, coordinates
/// within f32, at most `u32::MAX` triangles).
pub(super) fn write(
    out: &mut dyn Write,
    meshes: &[(String, Tile)],
    units: Units,
    control: Control,
) -> io::Result<()> {
    let mut header = [0u8; 80];
    let text = format!("{HEADER} (1 model unit = {} mm)", units.millimetres_per_unit());
    let text = &text.as_bytes()[..text.len().min(80)];
    header[..text.len()].copy_from_slice(text);
    out.write_all(&header)?;
    let count: usize = meshes.iter().map(|(_, t)| t.triangles.len()).sum();
    let count = u32::try_from(count)
        .map_err(|_| io::Error::new(io::ErrorKind::InvalidInput, "too many triangles for STL"))?;
    out.write_all(&count.to_le_bytes())?;
    let mut record = [0u8; RECORD];
    for (index, (_, tile)) in meshes.iter().enumerate() {
        control.report(index as f64 / meshes.len() as f64);
        for t in &tile.triangles {
            let [a, b, c] = t.map(|i| tile.vertices[i as usize]);
            let normal = (b - a).cross(c - a).normalize_or_zero();
            for (k, v) in [normal, a, b, c].iter().enumerate() {
                for (j, x) in v.as_vec3().to_array().iter().enumerate() {
                    let at = 12 * k + 4 * j;
                    record[at..at + 4].copy_from_slice(&x.to_le_bytes());
                }
            }
            out.write_all(&record)?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use glam::Vec3;

    use super::*;
    use crate::export::fixtures::cube_and_box;
    use crate::export::write_meshes;

    fn f32_at(bytes: &[u8], at: usize) -> f32 {
        f32::from_le_bytes(bytes[at..at + 4].try_into().expect("4 bytes"))
    }

    fn vec_at(bytes: &[u8], at: usize) -> Vec3 {
        Vec3::new(f32_at(bytes, at), f32_at(bytes, at + 4), f32_at(bytes, at + 8))
    }

    #[test]
    fn stl_has_the_binary_layout_unit_normals_and_the_volume() {
        let dir = tempfile::tempdir().expect("temp dir");
        let path = dir.path().join("tiles.stl");
        let meshes = cube_and_box();
        write_meshes(&path, &meshes).expect("export succeeds");
        let bytes = std::fs::read(&path).expect("readable");
        let n: usize = meshes.iter().map(|(_, t)| t.triangles.len()).sum();
        assert_eq!(bytes.len(), 84 + RECORD * n);
        assert!(!bytes.starts_with(b"solid"));
        let count = u32::from_le_bytes(bytes[80..84].try_into().expect("4 bytes"));
        assert_eq!(count as usize, n);

        let mut volume = 0.0f64;
        for k in 0..n {
            let at = 84 + RECORD * k;
            let normal = vec_at(&bytes, at);
            let [a, b, c] = [1, 2, 3].map(|j| vec_at(&bytes, at + 12 * j));
            assert!((normal.length() - 1.0).abs() < 1e-6, "triangle {k}: |n| = {}", normal.length());
            let winding = (b - a).cross(c - a).normalize();
            assert!(normal.dot(winding) > 1.0 - 1e-6, "triangle {k}: normal against winding");
            assert_eq!(&bytes[at + 48..at + 50], &[0, 0]);
            let [a, b, c] = [a, b, c].map(|v| v.as_dvec3());
            volume += a.dot(b.cross(c)) / 6.0;
        }
        let expected: f64 = meshes.iter().map(|(_, t)| t.volume()).sum();
        assert!((volume - expected).abs() < 1e-6, "{volume} vs {expected}");
    }

    #[test]
    fn stl_of_no_meshes_is_header_and_zero_count() {
        let mut out = Vec::new();
        write(&mut out, &[], Units::Millimetres, Control::default()).expect("in-memory write");
        assert_eq!(out.len(), 84);
        assert_eq!(&out[80..], &[0, 0, 0, 0]);
    }
}
