//! The mesh exporters (OBJ, STL, PLY, 3MF) on arbitrary named meshes and units: either a
//! named input error with no file and no temporary left, or a file that a reader written
//! here from the formats' specifications reads back to the same names, coordinates (in
//! millimetres for the unitless formats, in the declared unit for 3MF; exact for the f64
//! formats, to f32 for STL) and triangles.
#![no_main]

use std::io::Read;
use std::path::Path;

use glam::DVec3;
use libfuzzer_sys::fuzz_target;
use tessera_core::export::{write_meshes_in, Units};
use tessera_core::tiles::{Neighbor, Tile};
use tessera_core::Error;

/// Bytes as a little cursor that yields zeros once it runs out.
struct Bytes<'a>(&'a [u8]);

impl Bytes<'_> {
    fn u8(&mut self) -> u8 {
        let (first, rest) = self.0.split_first().map_or((0, &[][..]), |(f, r)| (*f, r));
        self.0 = rest;
        first
    }
    fn f64(&mut self) -> f64 {
        let mode = self.u8();
        if mode == 255 {
            // Raw bits: NaN, infinities, huge and tiny values.
            f64::from_le_bytes(std::array::from_fn(|_| self.u8()))
        } else {
            f64::from(i16::from_le_bytes([self.u8(), self.u8()])) / f64::from(1 + (mode % 64))
        }
    }
}

/// The name the exporters promise for mesh `index`: control characters as `_`, an empty name
/// as `mesh<index>`.
fn expected_name(name: &str, index: usize) -> String {
    if name.is_empty() {
        format!("mesh{index}")
    } else {
        name.chars().map(|c| if c.is_control() { '_' } else { c }).collect()
    }
}

struct Read3 {
    name: Option<String>,
    vertices: Vec<DVec3>,
    triangles: Vec<[u32; 3]>,
}

fn read_obj(text: &str) -> Vec<Read3> {
    let mut out: Vec<Read3> = Vec::new();
    let (mut seen, mut base) = (0u32, 0u32);
    for line in text.split('\n') {
        if let Some(name) = line.strip_prefix("o ") {
            base = seen;
            out.push(Read3 { name: Some(name.to_string()), vertices: Vec::new(), triangles: Vec::new() });
        } else if let Some(v) = line.strip_prefix("v ") {
            let x: Vec<f64> = v.split(' ').map(|w| w.parse().expect("a number")).collect();
            assert_eq!(x.len(), 3, "{line}");
            out.last_mut().expect("v after o").vertices.push(DVec3::new(x[0], x[1], x[2]));
            seen += 1;
        } else if let Some(f) = line.strip_prefix("f ") {
            let i: Vec<u32> = f.split(' ').map(|w| w.parse::<u32>().expect("an index") - 1 - base).collect();
            out.last_mut().expect("f after o").triangles.push([i[0], i[1], i[2]]);
        } else {
            assert!(line.is_empty() || line.starts_with('#'), "unexpected OBJ line {line:?}");
        }
    }
    out
}

/// PLY: (names from the comments, every vertex, faces as (tile, global indices)).
fn read_ply(bytes: &[u8]) -> (Vec<String>, Vec<DVec3>, Vec<(i32, [u32; 3])>) {
    let end = bytes.windows(11).position(|w| w == b"end_header\n").expect("end_header") + 11;
    let header = std::str::from_utf8(&bytes[..end]).expect("UTF-8 header");
    let mut names = Vec::new();
    let (mut nv, mut nf) = (0usize, 0usize);
    for line in header.split('\n') {
        if let Some(rest) = line.strip_prefix("comment tile ") {
            let (index, name) = rest.split_once(' ').expect("index and name");
            assert_eq!(index.parse::<usize>().expect("index"), names.len());
            names.push(name.to_string());
        } else if let Some(n) = line.strip_prefix("element vertex ") {
            nv = n.parse().expect("count");
        } else if let Some(n) = line.strip_prefix("element face ") {
            nf = n.parse().expect("count");
        }
    }
    let body = &bytes[end..];
    assert_eq!(body.len(), 24 * nv + 17 * nf, "PLY body size");
    let f = |at: usize| f64::from_le_bytes(body[at..at + 8].try_into().expect("8 bytes"));
    let vertices = (0..nv).map(|i| DVec3::new(f(24 * i), f(24 * i + 8), f(24 * i + 16))).collect();
    let faces = (0..nf)
        .map(|k| {
            let r = &body[24 * nv + 17 * k..24 * nv + 17 * (k + 1)];
            assert_eq!(r[0], 3);
            let u = |at: usize| u32::from_le_bytes(r[at..at + 4].try_into().expect("4 bytes"));
            (i32::from_le_bytes(r[13..17].try_into().expect("4 bytes")), [u(1), u(5), u(9)])
        })
        .collect();
    (names, vertices, faces)
}

fn unescape(text: &str) -> String {
    text.replace("&lt;", "<").replace("&gt;", ">").replace("&quot;", "\"").replace("&apos;", "'").replace("&amp;", "&")
}

fn attribute(tag: &str, name: &str) -> String {
    let key = format!(" {name}=\"");
    let start = tag.find(&key).unwrap_or_else(|| panic!("no {name} in {tag}")) + key.len();
    let len = tag[start..].find('"').expect("closing quote");
    unescape(&tag[start..start + len])
}

/// 3MF: (unit, objects).
fn read_3mf(path: &Path) -> (String, Vec<Read3>) {
    let mut zip = zip::ZipArchive::new(std::fs::File::open(path).expect("open")).expect("a ZIP package");
    let mut model = String::new();
    zip.by_name("3D/3dmodel.model").expect("the model part").read_to_string(&mut model).expect("UTF-8 model");
    let mut unit = String::new();
    let mut out: Vec<Read3> = Vec::new();
    for tag in model.split('<').skip(1) {
        let tag = tag.split('>').next().expect("tag");
        if tag.starts_with("model ") {
            unit = attribute(tag, "unit");
        } else if tag.starts_with("object ") {
            assert_eq!(attribute(tag, "id"), (out.len() + 1).to_string());
            out.push(Read3 { name: Some(attribute(tag, "name")), vertices: Vec::new(), triangles: Vec::new() });
        } else if tag.starts_with("vertex ") {
            let c = |a: &str| attribute(tag, a).parse::<f64>().expect("a number");
            out.last_mut().expect("vertex in object").vertices.push(DVec3::new(c("x"), c("y"), c("z")));
        } else if tag.starts_with("triangle ") {
            let c = |a: &str| attribute(tag, a).parse::<u32>().expect("an index");
            out.last_mut().expect("triangle in object").triangles.push([c("v1"), c("v2"), c("v3")]);
        }
    }
    (unit, out)
}

fn same(read: &[Read3], meshes: &[(String, Tile)], scale: f64) {
    assert_eq!(read.len(), meshes.len());
    for (index, (r, (name, tile))) in read.iter().zip(meshes).enumerate() {
        assert_eq!(r.name.as_deref(), Some(expected_name(name, index).as_str()));
        assert_eq!(r.vertices.len(), tile.vertices.len());
        for (a, b) in r.vertices.iter().zip(&tile.vertices) {
            assert_eq!(*a, *b * scale, "mesh {index}");
        }
        assert_eq!(r.triangles, tile.triangles, "mesh {index}");
    }
}

fuzz_target!(|data: &[u8]| {
    let mut bytes = Bytes(data);
    let units = Units::ALL[usize::from(bytes.u8()) % Units::ALL.len()];
    let mut meshes = Vec::new();
    for _ in 0..(bytes.u8() % 4) + 1 {
        let len = usize::from(bytes.u8() % 8);
        let raw: Vec<u8> = (0..len).map(|_| bytes.u8()).collect();
        let name = String::from_utf8_lossy(&raw).into_owned();
        let nv = usize::from(bytes.u8() % 10);
        let vertices: Vec<DVec3> = (0..nv).map(|_| DVec3::new(bytes.f64(), bytes.f64(), bytes.f64())).collect();
        let nt = usize::from(bytes.u8() % 12);
        let range = nv as u8 + 2; // indices past the vertices too
        let triangles: Vec<[u32; 3]> =
            (0..nt).map(|_| std::array::from_fn(|_| u32::from(bytes.u8() % range))).collect();
        let neighbors = vec![Neighbor::Top; nt];
        meshes.push((name, Tile { vertices, triangles, neighbors }));
    }
    let dir = tempfile::tempdir().expect("a temporary directory");
    let mm = units.millimetres_per_unit();
    for ext in ["obj", "stl", "ply", "3mf"] {
        let path = dir.path().join(format!("t.{ext}"));
        match write_meshes_in(&path, &meshes, units) {
            Err(e) => {
                assert!(matches!(e, Error::Input(_) | Error::Budget { .. }), "{ext}: unexpected error {e:?}");
                assert!(e.to_string().contains("mesh "), "{ext}: the error names the mesh: {e}");
                let left: Vec<_> = std::fs::read_dir(dir.path()).expect("list").collect();
                assert!(left.is_empty(), "{ext}: a failed export left {left:?}");
                continue;
            }
            Ok(()) => {}
        }
        let left = std::fs::read_dir(dir.path()).expect("list").count();
        assert_eq!(left, 1, "{ext}: exactly the file, no temporary");
        match ext {
            "obj" => same(&read_obj(&std::fs::read_to_string(&path).expect("UTF-8 OBJ")), &meshes, mm),
            "ply" => {
                let (names, vertices, faces) = read_ply(&std::fs::read(&path).expect("read"));
                let mut base = 0u32;
                let mut k = 0;
                let mut v = 0;
                for (index, (name, tile)) in meshes.iter().enumerate() {
                    assert_eq!(names[index], expected_name(name, index));
                    for p in &tile.vertices {
                        assert_eq!(vertices[v], *p * mm);
                        v += 1;
                    }
                    for t in &tile.triangles {
                        assert_eq!(faces[k], (index as i32, t.map(|i| i + base)));
                        k += 1;
                    }
                    base += tile.vertices.len() as u32;
                }
                assert_eq!((v, k), (vertices.len(), faces.len()));
            }
            "stl" => {
                let b = std::fs::read(&path).expect("read");
                assert!(!b.starts_with(b"solid"), "a binary STL must not start with 'solid'");
                let count = u32::from_le_bytes(b[80..84].try_into().expect("count")) as usize;
                assert_eq!(b.len(), 84 + 50 * count);
                let f = |at: usize| f32::from_le_bytes(b[at..at + 4].try_into().expect("4 bytes"));
                let mut k = 0;
                for (_, tile) in &meshes {
                    for t in &tile.triangles {
                        let at = 84 + 50 * k;
                        for (j, &i) in t.iter().enumerate() {
                            let p = (tile.vertices[i as usize] * mm).as_vec3();
                            let got = [f(at + 12 + 12 * j), f(at + 16 + 12 * j), f(at + 20 + 12 * j)];
                            assert_eq!(got, p.to_array(), "triangle {k}");
                        }
                        let n = glam::Vec3::new(f(at), f(at + 4), f(at + 8));
                        assert!(n == glam::Vec3::ZERO || (n.length() - 1.0).abs() < 1e-5, "normal {n}");
                        k += 1;
                    }
                }
                assert_eq!(k, count);
            }
            _ => {
                let (unit, read) = read_3mf(&path);
                let expected = match units {
                    Units::Millimetres => "millimeter",
                    Units::Centimetres => "centimeter",
                    Units::Metres => "meter",
                    Units::Inches => "inch",
                    Units::Feet => "foot",
                };
                assert_eq!(unit, expected);
                same(&read, &meshes, 1.0);
            }
        }
        std::fs::remove_file(&path).expect("remove");
    }
});
