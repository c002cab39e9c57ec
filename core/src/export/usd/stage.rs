//! The stage of a [`Scene`] as an Sdf layer, serialised by the `openusd` crate to `.usda`
//! (its text writer) or `.usdc` (its crate writer).

use std::collections::HashMap;
use std::io::Cursor;

use glam::DVec3;
use openusd::gf::{self, f16};
use openusd::sdf::{
    self, ChildrenKey, FieldKey, LayerOffset, ListOp, Reference, SpecType, Specifier, Value, Variability,
};
use openusd::usda::TextWriter;
use openusd::usdc::CrateWriter;

use super::{Content, Layout, Origin, UsdOptions};
use crate::error::{Error, Result};
use crate::export::{clean_name, Format};
use crate::tiles::scene::{self, Placement, Scene};
use crate::tiles::Tile;

/// Serialise `content` as `format`.
pub(super) fn encode(format: Format, content: &Content, options: &UsdOptions) -> Result<Vec<u8>> {
    let layer = build(content, options)?;
    let failed = |e: sdf::FormatError| Error::Usd(format!("cannot encode the stage: {e}"));
    match format {
        Format::Usda => TextWriter::write_to_string(&layer.data).map(String::into_bytes).map_err(failed),
        Format::Usdc => {
            let mut out = Cursor::new(Vec::new());
            CrateWriter::write(&layer.data, &mut out).map_err(failed)?;
            Ok(out.into_inner())
        }
        other => Err(Error::Input(format!("{other:?} is not a USD format"))),
    }
}

/// An Sdf layer under construction: specs plus the child lists of every prim, which are
/// stored as fields once everything is added.
struct LayerBuilder {
    data: sdf::Data,
    prim_children: HashMap<String, Vec<String>>,
    property_children: HashMap<String, Vec<String>>,
}

/// How an attribute is declared.
#[derive(Clone, Copy, Default)]
struct Decl {
    custom: bool,
    uniform: bool,
    interpolation: Option<&'static str>,
}

const CUSTOM: Decl = Decl { custom: true, uniform: false, interpolation: None };
const UNIFORM: Decl = Decl { custom: false, uniform: true, interpolation: None };
const PLAIN: Decl = Decl { custom: false, uniform: false, interpolation: None };

impl LayerBuilder {
    fn new() -> LayerBuilder {
        LayerBuilder {
            data: sdf::Data::new(),
            prim_children: HashMap::new(),
            property_children: HashMap::new(),
        }
    }

    fn path(text: &str) -> Result<sdf::Path> {
        sdf::Path::new(text).map_err(|e| Error::Usd(format!("invalid prim path {text}: {e}")))
    }

    /// Add prim `name` under `parent` ("" for the pseudo-root); returns its path.
    fn prim(&mut self, parent: &str, name: &str, specifier: Specifier, type_name: &str) -> Result<String> {
        let path = format!("{parent}/{name}");
        let spec = self.data.create_spec(Self::path(&path)?, SpecType::Prim);
        spec.add(FieldKey::Specifier, Value::Specifier(specifier));
        if !type_name.is_empty() {
            spec.add(FieldKey::TypeName, Value::Token(type_name.into()));
        }
        self.prim_children.entry(parent.to_string()).or_default().push(name.to_string());
        Ok(path)
    }

    /// Set a metadata field of prim `path`.
    fn prim_field(&mut self, path: &str, key: &str, value: Value) -> Result<()> {
        let path = Self::path(path)?;
        let spec = self.data.spec_mut(&path).ok_or_else(|| Error::Usd(format!("no prim spec at {path}")))?;
        spec.add(key, value);
        Ok(())
    }

    /// Add attribute `name` of USD type `type_name` with a default value to prim `prim`.
    fn attr(&mut self, prim: &str, name: &str, type_name: &str, value: Value, decl: Decl) -> Result<()> {
        let path = Self::path(&format!("{prim}.{name}"))?;
        let spec = self.data.create_spec(path, SpecType::Attribute);
        spec.add(FieldKey::TypeName, Value::Token(type_name.into()));
        spec.add(FieldKey::Default, value);
        if decl.custom {
            spec.add(FieldKey::Custom, Value::Bool(true));
        }
        if decl.uniform {
            spec.add(FieldKey::Variability, Value::Variability(Variability::Uniform));
        }
        if let Some(interpolation) = decl.interpolation {
            spec.add("interpolation", Value::Token(interpolation.into()));
        }
        self.property_children.entry(prim.to_string()).or_default().push(name.to_string());
        Ok(())
    }

    /// Add relationship `name` to prim `prim` with explicit `targets`.
    fn rel(&mut self, prim: &str, name: &str, targets: &[String]) -> Result<()> {
        let targets = targets.iter().map(|t| Self::path(t)).collect::<Result<Vec<_>>>()?;
        let spec = self.data.create_spec(Self::path(&format!("{prim}.{name}"))?, SpecType::Relationship);
        spec.add(FieldKey::Variability, Value::Variability(Variability::Uniform));
        spec.add(FieldKey::TargetPaths, Value::PathListOp(ListOp::explicit(targets)));
        self.property_children.entry(prim.to_string()).or_default().push(name.to_string());
        Ok(())
    }

    /// Store the child lists and the layer metadata on the pseudo-root.
    fn finish(mut self, metadata: Vec<(&'static str, Value)>) -> Result<LayerBuilder> {
        let root = self.data.create_spec(sdf::Path::abs_root(), SpecType::PseudoRoot);
        for (key, value) in metadata {
            root.add(key, value);
        }
        for (parent, children) in std::mem::take(&mut self.prim_children) {
            let tokens = Value::TokenVec(children.into_iter().map(Into::into).collect());
            if parent.is_empty() {
                self.data
                    .spec_mut(&sdf::Path::abs_root())
                    .ok_or_else(|| Error::Usd("no pseudo-root spec".into()))?
                    .add(ChildrenKey::PrimChildren, tokens);
            } else {
                self.prim_field(&parent, ChildrenKey::PrimChildren.as_str(), tokens)?;
            }
        }
        for (prim, children) in std::mem::take(&mut self.property_children) {
            let tokens = Value::TokenVec(children.into_iter().map(Into::into).collect());
            self.prim_field(&prim, ChildrenKey::PropertyChildren.as_str(), tokens)?;
        }
        Ok(self)
    }
}

fn build(content: &Content, options: &UsdOptions) -> Result<LayerBuilder> {
    let mut layer = LayerBuilder::new();
    let world = layer.prim("", "World", Specifier::Def, "Xform")?;
    recipe(&mut layer, &world, content, options)?;
    match content {
        Content::Assembly { assembly, scene } => {
            placed(&mut layer, &world, scene, options, || assembly.placed_tiles())?
        }
        Content::Shell { shell, scene } => {
            placed(&mut layer, &world, scene, options, || shell.placed_tiles())?
        }
        Content::Meshes(meshes) => {
            let tiles = layer.prim(&world, "Tiles", Specifier::Def, "Xform")?;
            for (i, (name, tile)) in meshes.iter().enumerate() {
                let prim = layer.prim(&tiles, &identifier(name, i), Specifier::Def, "Mesh")?;
                mesh(&mut layer, &prim, tile, scene::palette(i))?;
            }
        }
    }
    let doc = format!("Tessera {} ({} layout)", env!("CARGO_PKG_VERSION"), options.layout.name());
    layer.finish(vec![
        (FieldKey::DefaultPrim.as_str(), Value::Token("World".into())),
        ("upAxis", Value::Token("Z".into())),
        ("metersPerUnit", Value::Double(options.units.meters_per_unit())),
        (FieldKey::Documentation.as_str(), Value::String(doc)),
    ])
}

/// `/World/Tiles` of an instancing plan in the layout of `options`; the flat layout writes
/// every placed mesh of `meshes` (in placement order).
fn placed(
    layer: &mut LayerBuilder,
    world: &str,
    scene: &Scene,
    options: &UsdOptions,
    meshes: impl FnOnce() -> Vec<(String, Tile)>,
) -> Result<()> {
    match options.layout {
        Layout::PointInstancer => point_instancer(layer, world, scene),
        Layout::Instanceable => instanceable(layer, world, scene),
        Layout::Flat => {
            let tiles = layer.prim(world, "Tiles", Specifier::Def, "Xform")?;
            for (placement, (name, tile)) in scene.placements.iter().zip(&meshes()) {
                let color = scene.prototypes[placement.prototype].color;
                let prim = layer.prim(&tiles, name, Specifier::Def, "Mesh")?;
                mesh(layer, &prim, tile, color)?;
                layer.attr(&prim, "tessera:shape", "int", Value::Int(index(placement.prototype)?), CUSTOM)?;
            }
            Ok(())
        }
    }
}

/// The `tessera:*` custom attributes of `/World`: generator, layout, units, grid, clearance
/// and the recipe (preset and every parameter, or the sites file and its JSON).
fn recipe(layer: &mut LayerBuilder, world: &str, content: &Content, options: &UsdOptions) -> Result<()> {
    let text = |s: &str| Value::String(s.to_string());
    let generator = format!("tessera {}", env!("CARGO_PKG_VERSION"));
    layer.attr(world, "tessera:generator", "string", text(&generator), CUSTOM)?;
    layer.attr(world, "tessera:layout", "string", text(options.layout.name()), CUSTOM)?;
    layer.attr(world, "tessera:units", "string", text(options.units.name()), CUSTOM)?;
    if let Content::Shell { shell, .. } = content {
        let grid = gf::vec2i(index(shell.grid[0])?, index(shell.grid[1])?);
        layer.attr(world, "tessera:grid", "int2", Value::Vec2i(grid), CUSTOM)?;
        layer.attr(world, "tessera:shell", "string", text(&shell.shell.to_string()), CUSTOM)?;
    }
    if let Content::Assembly { assembly, .. } = content {
        let grid = gf::vec2i(index(assembly.grid[0])?, index(assembly.grid[1])?);
        layer.attr(world, "tessera:grid", "int2", Value::Vec2i(grid), CUSTOM)?;
        let size = assembly.domain.size;
        layer.attr(
            world,
            "tessera:domainSize",
            "double3",
            Value::Vec3d(gf::vec3d(size.x, size.y, size.z)),
            CUSTOM,
        )?;
    }
    layer.attr(world, "tessera:clearance", "double", Value::Double(options.clearance), CUSTOM)?;
    match &options.origin {
        Origin::Unknown => {}
        Origin::Preset(recipe) => {
            layer.attr(world, "tessera:preset", "string", text(&recipe.preset), CUSTOM)?;
            let json =
                serde_json::to_string(recipe).map_err(|e| Error::Usd(format!("recipe as JSON: {e}")))?;
            layer.attr(world, "tessera:recipe", "string", text(&json), CUSTOM)?;
            for (key, value) in &recipe.params {
                let name = format!("tessera:params:{}", identifier(key, 0));
                layer.attr(world, &name, "double", Value::Double(*value), CUSTOM)?;
            }
        }
        Origin::Sites { file, json } => {
            // Sites given as text (not a file) have no file name.
            if !file.is_empty() {
                layer.attr(world, "tessera:sitesFile", "string", text(file), CUSTOM)?;
            }
            layer.attr(world, "tessera:sitesJson", "string", text(json), CUSTOM)?;
        }
    }
    Ok(())
}

/// `/World/Tiles` as a PointInstancer with its prototypes beneath it.
fn point_instancer(layer: &mut LayerBuilder, world: &str, scene: &Scene) -> Result<()> {
    let tiles = layer.prim(world, "Tiles", Specifier::Def, "PointInstancer")?;
    let scope = layer.prim(&tiles, "Prototypes", Specifier::Def, "Scope")?;
    let mut targets = Vec::with_capacity(scene.prototypes.len());
    for proto in &scene.prototypes {
        let prim = layer.prim(&scope, &proto.name, Specifier::Def, "Mesh")?;
        mesh(layer, &prim, &proto.mesh, proto.color)?;
        layer.attr(&prim, "tessera:tile", "int", Value::Int(index(proto.tile)?), CUSTOM)?;
        targets.push(prim);
    }
    let p = &scene.placements;
    let proto_indices = p.iter().map(|p| index(p.prototype)).collect::<Result<Vec<i32>>>()?;
    let positions = p.iter().map(|p| vec3f(p.position)).collect();
    let orientations = p.iter().map(|p| half_quaternion(p.orientation)).collect();
    let orientationsf = p
        .iter()
        .map(|p| {
            let q = p.orientation.as_quat();
            gf::quatf(q.w, q.x, q.y, q.z)
        })
        .collect();
    let scales = p.iter().map(|p| vec3f(p.scale)).collect();
    let ids = (0..p.len() as i64).collect();
    let names = p.iter().map(|p| p.name.clone()).collect();
    let (lo, hi) = instancer_extent(scene);

    layer.attr(&tiles, "protoIndices", "int[]", Value::IntVec(proto_indices), PLAIN)?;
    layer.attr(&tiles, "ids", "int64[]", Value::Int64Vec(ids), PLAIN)?;
    layer.attr(&tiles, "positions", "point3f[]", Value::Vec3fVec(positions), PLAIN)?;
    // Half-precision `orientations` for every reader, single-precision `orientationsf`
    // (preferred by readers that know it) for rotations exact to f32.
    layer.attr(&tiles, "orientations", "quath[]", Value::QuathVec(orientations), PLAIN)?;
    layer.attr(&tiles, "orientationsf", "quatf[]", Value::QuatfVec(orientationsf), PLAIN)?;
    layer.attr(&tiles, "scales", "float3[]", Value::Vec3fVec(scales), PLAIN)?;
    layer.attr(&tiles, "extent", "float3[]", Value::Vec3fVec(vec![vec3f(lo), vec3f(hi)]), PLAIN)?;
    layer.attr(&tiles, "tessera:instanceNames", "string[]", Value::StringVec(names), CUSTOM)?;
    layer.rel(&tiles, "prototypes", &targets)
}

/// Prototypes as an abstract `class` under `/World`, and one instanceable Xform per tile that
/// references its prototype and carries its transform as one `xformOp:transform`.
fn instanceable(layer: &mut LayerBuilder, world: &str, scene: &Scene) -> Result<()> {
    let classes = layer.prim(world, "Prototypes", Specifier::Class, "")?;
    let mut sources = Vec::with_capacity(scene.prototypes.len());
    for proto in &scene.prototypes {
        let prim = layer.prim(&classes, &proto.name, Specifier::Def, "Xform")?;
        let shape = layer.prim(&prim, "mesh", Specifier::Def, "Mesh")?;
        mesh(layer, &shape, &proto.mesh, proto.color)?;
        layer.attr(&prim, "tessera:tile", "int", Value::Int(index(proto.tile)?), CUSTOM)?;
        sources.push(prim);
    }
    let tiles = layer.prim(world, "Tiles", Specifier::Def, "Xform")?;
    for placement in &scene.placements {
        let prim = layer.prim(&tiles, &placement.name, Specifier::Def, "Xform")?;
        layer.prim_field(&prim, FieldKey::Instanceable.as_str(), Value::Bool(true))?;
        let reference = Reference {
            asset_path: String::new(),
            prim_path: LayerBuilder::path(&sources[placement.prototype])?,
            layer_offset: LayerOffset::IDENTITY,
            custom_data: HashMap::new(),
        };
        let references = ListOp { prepended_items: vec![reference], ..ListOp::default() };
        layer.prim_field(&prim, FieldKey::References.as_str(), Value::ReferenceListOp(references))?;
        layer.attr(&prim, "xformOp:transform", "matrix4d", Value::Matrix4d(matrix(placement)), PLAIN)?;
        let order = Value::TokenVec(vec!["xformOp:transform".into()]);
        layer.attr(&prim, "xformOpOrder", "token[]", order, UNIFORM)?;
    }
    Ok(())
}

/// A `UsdGeom.Mesh`'s attributes: points, triangles, extent, no subdivision, per-face normals
/// as a primvar and one display colour.
fn mesh(layer: &mut LayerBuilder, prim: &str, tile: &Tile, color: [f32; 3]) -> Result<()> {
    let points = tile.vertices.iter().map(|&v| vec3f(v)).collect();
    let counts = vec![3; tile.triangles.len()];
    let indices = tile
        .triangles
        .iter()
        .flatten()
        .map(|&i| i32::try_from(i).map_err(|_| Error::Usd(format!("{prim}: vertex index {i} exceeds int32"))))
        .collect::<Result<Vec<i32>>>()?;
    let normals = tile
        .triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| tile.vertices[i as usize]);
            vec3f((b - a).cross(c - a).normalize_or_zero())
        })
        .collect();
    let (lo, hi) = bounds(std::iter::once(tile));
    let uniform = Decl { interpolation: Some("uniform"), ..PLAIN };
    let constant = Decl { interpolation: Some("constant"), ..PLAIN };
    layer.attr(prim, "points", "point3f[]", Value::Vec3fVec(points), PLAIN)?;
    layer.attr(prim, "faceVertexCounts", "int[]", Value::IntVec(counts), PLAIN)?;
    layer.attr(prim, "faceVertexIndices", "int[]", Value::IntVec(indices), PLAIN)?;
    layer.attr(prim, "extent", "float3[]", Value::Vec3fVec(vec![vec3f(lo), vec3f(hi)]), PLAIN)?;
    layer.attr(prim, "subdivisionScheme", "token", Value::Token("none".into()), UNIFORM)?;
    layer.attr(prim, "primvars:normals", "normal3f[]", Value::Vec3fVec(normals), uniform)?;
    let color = gf::vec3f(color[0], color[1], color[2]);
    layer.attr(prim, "primvars:displayColor", "color3f[]", Value::Vec3fVec(vec![color]), constant)
}

/// The PointInstancer's extent as USD computes it: every prototype's extent box, its eight
/// corners placed by each instance, bounded.
fn instancer_extent(scene: &Scene) -> (DVec3, DVec3) {
    let boxes: Vec<(DVec3, DVec3)> =
        scene.prototypes.iter().map(|p| bounds(std::iter::once(&p.mesh))).collect();
    let mut lo = DVec3::INFINITY;
    let mut hi = DVec3::NEG_INFINITY;
    for placement in &scene.placements {
        let (a, b) = boxes[placement.prototype];
        for corner in 0..8 {
            let pick = |bit: usize, lo: f64, hi: f64| if corner & bit == 0 { lo } else { hi };
            let p = placement.apply(DVec3::new(pick(1, a.x, b.x), pick(2, a.y, b.y), pick(4, a.z, b.z)));
            lo = lo.min(p);
            hi = hi.max(p);
        }
    }
    if lo.is_finite() && hi.is_finite() {
        (lo, hi)
    } else {
        (DVec3::ZERO, DVec3::ZERO)
    }
}

/// Axis-aligned bounds of the vertices of `tiles` (zero for no vertices).
fn bounds<'a>(tiles: impl Iterator<Item = &'a Tile>) -> (DVec3, DVec3) {
    let (lo, hi) = tiles.fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(lo, hi), tile| {
        let (a, b) = tile.bounds();
        (lo.min(a), hi.max(b))
    });
    if lo.is_finite() && hi.is_finite() {
        (lo, hi)
    } else {
        (DVec3::ZERO, DVec3::ZERO)
    }
}

/// The placement as a USD matrix (row vectors: `p' = p * M`, translation in the last row).
fn matrix(placement: &Placement) -> gf::Matrix4d {
    let m = placement.linear();
    let (c, t) = ([m.x_axis, m.y_axis, m.z_axis], placement.position);
    gf::Matrix4d([
        c[0].x, c[0].y, c[0].z, 0.0, //
        c[1].x, c[1].y, c[1].z, 0.0, //
        c[2].x, c[2].y, c[2].z, 0.0, //
        t.x, t.y, t.z, 1.0,
    ])
}

/// `q` rounded to half precision (`orientations`): 1e-3 of rotation at worst (11-bit
/// mantissa), which is why `orientationsf` is written beside it.
fn half_quaternion(q: glam::DQuat) -> gf::Quath {
    gf::quath(f16::from_f64(q.w), f16::from_f64(q.x), f16::from_f64(q.y), f16::from_f64(q.z))
}

fn vec3f(v: DVec3) -> gf::Vec3f {
    gf::vec3f(v.x as f32, v.y as f32, v.z as f32)
}

fn index(i: usize) -> Result<i32> {
    i32::try_from(i).map_err(|_| Error::Usd(format!("index {i} exceeds the int32 range of USD")))
}

/// A valid USD prim name for mesh `index` called `name`: characters outside `[A-Za-z0-9_]`
/// become `_`, and a leading digit (or an empty name) gets a `mesh` / `_` prefix.
fn identifier(name: &str, index: usize) -> String {
    let name = clean_name(name, index);
    let mut out: String = name.chars().map(|c| if c.is_ascii_alphanumeric() { c } else { '_' }).collect();
    if out.starts_with(|c: char| c.is_ascii_digit()) {
        out.insert(0, '_');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn named_meshes_become_a_flat_stage_in_both_formats() {
        let dir = tempfile::tempdir().expect("temp dir");
        let meshes = crate::export::fixtures::cube_and_box();
        for name in ["flat.usda", "flat.usdc"] {
            let path = dir.path().join(name);
            crate::export::write_meshes(&path, &meshes).expect("export succeeds");
            let data: Box<dyn sdf::AbstractData> = if name.ends_with(".usda") {
                Box::new(openusd::usda::read_file(&path).expect("text layer parses"))
            } else {
                openusd::usdc::read_file(&path).expect("crate layer reads")
            };
            for mesh in ["/World/Tiles/cube", "/World/Tiles/box"] {
                let path = sdf::Path::new(mesh).expect("path");
                assert_eq!(data.spec_type(&path), Some(SpecType::Prim), "{name} {mesh}");
                let type_name = data.get_field(&path, FieldKey::TypeName.as_str()).expect("typed");
                assert_eq!(*type_name, Value::Token("Mesh".into()), "{name} {mesh}");
            }
        }
        let names: Vec<String> = std::fs::read_dir(dir.path())
            .expect("readable")
            .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names.len(), 2, "{names:?}");
    }

    #[test]
    fn identifiers_are_valid_prim_names() {
        assert_eq!(identifier("tile_3_0_1", 0), "tile_3_0_1");
        assert_eq!(identifier("a b-c.d", 0), "a_b_c_d");
        assert_eq!(identifier("3d", 0), "_3d");
        assert_eq!(identifier("", 7), "mesh7");
        assert_eq!(identifier("é", 0), "_");
    }

    #[test]
    fn matrix_puts_translation_in_the_last_row_and_columns_as_rows() {
        let placement = Placement {
            name: "t".into(),
            tile: 0,
            cell: [0, 0],
            prototype: 0,
            position: DVec3::new(1.0, 2.0, 3.0),
            orientation: glam::DQuat::from_rotation_z(std::f64::consts::FRAC_PI_2),
            scale: DVec3::new(1.0, 1.0, -1.0),
        };
        let m = matrix(&placement).0;
        // Row vector (1, 0, 0, 1) * M = image of the x axis, plus translation.
        let p = [1.0, 0.0, 0.0, 1.0];
        let image: Vec<f64> = (0..3).map(|j| (0..4).map(|i| p[i] * m[4 * i + j]).sum()).collect();
        let expected = placement.apply(DVec3::X);
        assert!((DVec3::new(image[0], image[1], image[2]) - expected).length() < 1e-12);
    }
}
