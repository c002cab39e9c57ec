//! Wavefront OBJ: one `o <name>` object per mesh, `v` lines in shortest round-trip f64
//! form (millimetres: OBJ has no unit, the caller has scaled the meshes), `f` lines with
//! global 1-based indices.

use std::io::{self, Write};

use super::{clean_name, Units};
use crate::job::Control;
use crate::tiles::Tile;

/// Write `meshes` as OBJ text (validated by the caller: indices in range, finite vertices).
pub(super) fn write(
    out: &mut dyn Write,
    meshes: &[(String, Tile)],
    units: Units,
    control: Control,
) -> io::Result<()> {
    writeln!(out, "# tessera")?;
    writeln!(out, "# units: mm (1 model unit = {} mm)", units.millimetres_per_unit())?;
    let mut base: u64 = 1;
    for (index, (name, tile)) in meshes.iter().enumerate() {
        control.report(index as f64 / meshes.len() as f64);
        writeln!(out, "o {}", clean_name(name, index))?;
        for v in &tile.vertices {
            writeln!(out, "v {} {} {}", v.x, v.y, v.z)?;
        }
        for t in &tile.triangles {
            let [a, b, c] = t.map(|i| base + u64::from(i));
            writeln!(out, "f {a} {b} {c}")?;
        }
        base += tile.vertices.len() as u64;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use glam::DVec3;

    use super::*;
    use crate::export::fixtures::cube_and_box;
    use crate::export::write_meshes;
    use crate::tiles::signed_volume;

    /// One parsed `o` object: its name, vertices and triangles with indices local to it.
    struct Object {
        name: String,
        vertices: Vec<DVec3>,
        triangles: Vec<[u32; 3]>,
    }

    /// A minimal OBJ reader: `o`, `v`, `f` with positive global indices; panics on anything
    /// else, so unexpected output fails the test.
    fn parse(text: &str) -> Vec<Object> {
        let mut objects: Vec<Object> = Vec::new();
        let mut seen = 0u32;
        let mut base = 0u32;
        for line in text.lines() {
            let mut words = line.split_whitespace();
            match words.next() {
                Some("#") | None => {}
                Some("o") => {
                    base = seen;
                    objects.push(Object {
                        name: line[2..].to_string(),
                        vertices: Vec::new(),
                        triangles: Vec::new(),
                    });
                }
                Some(kind) => {
                    let object = objects.last_mut().expect("data after an `o` line");
                    let numbers: Vec<&str> = words.collect();
                    assert_eq!(numbers.len(), 3, "{line}");
                    if kind == "v" {
                        let [x, y, z] = [0, 1, 2].map(|k| numbers[k].parse::<f64>().expect("f64"));
                        object.vertices.push(DVec3::new(x, y, z));
                        seen += 1;
                    } else {
                        assert_eq!(kind, "f", "{line}");
                        let t = [0, 1, 2].map(|k| {
                            let global = numbers[k].parse::<u32>().expect("index");
                            assert!(global > base && global <= seen, "{line}");
                            global - 1 - base
                        });
                        object.triangles.push(t);
                    }
                }
            }
        }
        objects
    }

    #[test]
    fn obj_round_trips_names_counts_coordinates_and_volume() {
        let dir = tempfile::tempdir().expect("temp dir");
        let path = dir.path().join("tiles.obj");
        let mut meshes = cube_and_box();
        // Coordinates that need all 17 digits to round-trip.
        meshes[0].1.vertices[6] += DVec3::new(0.1 + 0.2 - 0.3, 1.0 / 3.0 - 1.0 / 3.0, 0.0);
        meshes[1].1 = meshes[1].1.translated(DVec3::new(1.0 / 3.0, 2.0f64.sqrt(), -1e-7));
        write_meshes(&path, &meshes).expect("export succeeds");
        let text = std::fs::read_to_string(&path).expect("readable");
        assert_eq!(text.lines().next(), Some("# tessera"));
        let objects = parse(&text);
        assert_eq!(objects.len(), meshes.len());
        for (object, (name, tile)) in objects.iter().zip(&meshes) {
            assert_eq!(&object.name, name);
            assert_eq!(object.vertices, tile.vertices, "{name}: coordinates round-trip exactly");
            assert_eq!(object.triangles, tile.triangles, "{name}");
            let volume = signed_volume(&object.vertices, &object.triangles);
            assert!((volume - tile.volume()).abs() < 1e-12, "{name}: {volume}");
        }
    }

    #[test]
    fn obj_of_no_meshes_is_just_the_header_and_its_unit() {
        let mut out = Vec::new();
        write(&mut out, &[], Units::Millimetres, Control::default()).expect("in-memory write");
        assert_eq!(out, b"# tessera\n# units: mm (1 model unit = 1 mm)\n");
    }
}
