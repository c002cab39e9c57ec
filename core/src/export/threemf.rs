//! 3MF (3MF Core Specification 1.x): an OPC ZIP package with `[Content_Types].xml`,
//! `_rels/.rels` and the model part `3D/3dmodel.model` holding one mesh object and one build
//! item per tile, in the model's `unit` (millimetres unless told otherwise).

use std::io::{self, Cursor, Write};

use zip::write::SimpleFileOptions;
use zip::{CompressionMethod, ZipWriter};

use super::{clean_name, Units};
use crate::job::Control;
use crate::tiles::Tile;

/// Namespace of the 3MF core model (`http://schemas.microsoft.com/3dmanufacturing/core/2015/02`).
const CORE_NAMESPACE: &str = "http://schemas.microsoft.com/3dmanufacturing/core/2015/02";

/// Path of the model part inside the package.
const MODEL_PART: &str = "3D/3dmodel.model";

const CONTENT_TYPES: &str = concat!(
    r#"<?xml version="1.0" encoding="UTF-8"?>"#,
    "\n",
    r#"<Types xmlns="http://schemas.openxmlformats.org/package/2006/content-types">"#,
    "\n",
    r#"  <Default Extension="rels" ContentType="application/vnd.openxmlformats-package.relationships+xml"/>"#,
    "\n",
    r#"  <Default Extension="model" ContentType="application/vnd.ms-package.3dmanufacturing-3dmodel+xml"/>"#,
    "\n",
    "</Types>\n",
);

const RELATIONSHIPS: &str = concat!(
    r#"<?xml version="1.0" encoding="UTF-8"?>"#,
    "\n",
    r#"<Relationships xmlns="http://schemas.openxmlformats.org/package/2006/relationships">"#,
    "\n",
    r#"  <Relationship Target="/3D/3dmodel.model" Id="rel0" Type="http://schemas.microsoft.com/3dmanufacturing/2013/01/3dmodel"/>"#,
    "\n",
    "</Relationships>\n",
);

/// Write `meshes` as a 3MF package (validated by the caller: indices in range, finite
/// vertices, at least 3 vertices and 1 triangle of distinct vertices per mesh).
pub(super) fn write(
    out: &mut dyn Write,
    meshes: &[(String, Tile)],
    units: Units,
    control: Control,
) -> io::Result<()> {
    // The ZIP central directory needs a seekable sink, so the package is assembled in memory.
    let mut zip = ZipWriter::new(Cursor::new(Vec::new()));
    let options = SimpleFileOptions::default().compression_method(CompressionMethod::Deflated);
    zip.start_file("[Content_Types].xml", options)?;
    zip.write_all(CONTENT_TYPES.as_bytes())?;
    zip.start_file("_rels/.rels", options)?;
    zip.write_all(RELATIONSHIPS.as_bytes())?;
    zip.start_file(MODEL_PART, options)?;
    write_model(&mut io::BufWriter::new(&mut zip), meshes, units, control)?;
    let package = zip.finish()?.into_inner();
    out.write_all(&package)
}

/// The model part: object ids are `1..=n` in mesh order, vertex indices local to each object.
fn write_model(
    out: &mut impl Write,
    meshes: &[(String, Tile)],
    units: Units,
    control: Control,
) -> io::Result<()> {
    writeln!(out, r#"<?xml version="1.0" encoding="UTF-8"?>"#)?;
    let unit = units.three_mf_name();
    writeln!(out, r#"<model unit="{unit}" xml:lang="en-US" xmlns="{CORE_NAMESPACE}">"#)?;
    writeln!(out, r#"  <metadata name="Application">tessera</metadata>"#)?;
    writeln!(out, "  <resources>")?;
    for (index, (name, tile)) in meshes.iter().enumerate() {
        control.report(index as f64 / meshes.len() as f64);
        let name = escape(&clean_name(name, index));
        writeln!(out, r#"    <object id="{}" type="model" name="{name}">"#, index + 1)?;
        writeln!(out, "      <mesh>")?;
        writeln!(out, "        <vertices>")?;
        for v in &tile.vertices {
            writeln!(out, r#"          <vertex x="{}" y="{}" z="{}"/>"#, v.x, v.y, v.z)?;
        }
        writeln!(out, "        </vertices>")?;
        writeln!(out, "        <triangles>")?;
        for [a, b, c] in &tile.triangles {
            writeln!(out, r#"          <triangle v1="{a}" v2="{b}" v3="{c}"/>"#)?;
        }
        writeln!(out, "        </triangles>")?;
        writeln!(out, "      </mesh>")?;
        writeln!(out, "    </object>")?;
    }
    writeln!(out, "  </resources>")?;
    writeln!(out, "  <build>")?;
    for index in 0..meshes.len() {
        writeln!(out, r#"    <item objectid="{}"/>"#, index + 1)?;
    }
    writeln!(out, "  </build>")?;
    writeln!(out, "</model>")?;
    out.flush()
}

/// `text` as an XML attribute value (without control characters: see [`clean_name`]).
fn escape(text: &str) -> String {
    let mut escaped = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => escaped.push_str("&amp;"),
            '<' => escaped.push_str("&lt;"),
            '>' => escaped.push_str("&gt;"),
            '"' => escaped.push_str("&quot;"),
            '\'' => escaped.push_str("&apos;"),
            c => escaped.push(c),
        }
    }
    escaped
}

#[cfg(test)]
mod tests {
    use std::io::Read;

    use glam::DVec3;
    use zip::ZipArchive;

    use super::*;
    use crate::export::fixtures::cube_and_box;
    use crate::export::write_meshes;
    use crate::tiles::signed_volume;

    /// The value of attribute `name` in the tag text `tag`.
    fn attribute<'a>(tag: &'a str, name: &str) -> &'a str {
        let key = format!(" {name}=\"");
        let start = tag.find(&key).unwrap_or_else(|| panic!("no {name} in {tag}")) + key.len();
        let len = tag[start..].find('"').expect("closing quote");
        &tag[start..start + len]
    }

    /// Every `<element ...>` tag of `xml` (its text between `<element` and `>`).
    fn tags<'a>(xml: &'a str, element: &str) -> Vec<&'a str> {
        let open = format!("<{element} ");
        xml.match_indices(&open)
            .map(|(at, _)| {
                let end = xml[at..].find('>').expect("tag end");
                &xml[at..at + end]
            })
            .collect()
    }

    fn read_part(archive: &mut ZipArchive<Cursor<Vec<u8>>>, name: &str) -> String {
        let mut text = String::new();
        archive
            .by_name(name)
            .unwrap_or_else(|e| panic!("part {name}: {e}"))
            .read_to_string(&mut text)
            .expect("UTF-8 part");
        text
    }

    #[test]
    fn threemf_package_has_one_object_per_mesh_with_counts_names_and_volume() {
        let dir = tempfile::tempdir().expect("temp dir");
        let path = dir.path().join("tiles.3mf");
        let mut meshes = cube_and_box();
        meshes[0].0 = r#"cube <1> & "friends'"#.to_string();
        meshes[1].1 = meshes[1].1.translated(DVec3::new(0.25, -1.0 / 3.0, 7.0));
        write_meshes(&path, &meshes).expect("export succeeds");

        let bytes = std::fs::read(&path).expect("readable");
        let mut archive = ZipArchive::new(Cursor::new(bytes)).expect("a ZIP archive");
        let mut names: Vec<&str> = archive.file_names().collect();
        names.sort();
        assert_eq!(names, ["3D/3dmodel.model", "[Content_Types].xml", "_rels/.rels"]);

        let types = read_part(&mut archive, "[Content_Types].xml");
        assert!(types.contains(
            r#"Extension="model" ContentType="application/vnd.ms-package.3dmanufacturing-3dmodel+xml""#
        ));
        let rels = read_part(&mut archive, "_rels/.rels");
        assert!(rels.contains(r#"Target="/3D/3dmodel.model""#));

        let model = read_part(&mut archive, MODEL_PART);
        let root = tags(&model, "model");
        assert_eq!(root.len(), 1);
        assert_eq!(attribute(root[0], "unit"), "millimeter");
        assert_eq!(attribute(root[0], "xmlns"), CORE_NAMESPACE);

        let objects: Vec<&str> = model.split("<object ").skip(1).collect();
        assert_eq!(objects.len(), meshes.len());
        for (k, (object, (_, tile))) in objects.iter().zip(&meshes).enumerate() {
            let object = format!("<object {}", object.split("</object>").next().expect("object"));
            let head = tags(&object, "object")[0];
            assert_eq!(attribute(head, "id"), (k + 1).to_string());
            assert_eq!(attribute(head, "type"), "model");
            let vertices: Vec<DVec3> = tags(&object, "vertex")
                .iter()
                .map(|t| {
                    let [x, y, z] = ["x", "y", "z"].map(|a| attribute(t, a).parse().expect("number"));
                    DVec3::new(x, y, z)
                })
                .collect();
            let triangles: Vec<[u32; 3]> = tags(&object, "triangle")
                .iter()
                .map(|t| ["v1", "v2", "v3"].map(|a| attribute(t, a).parse().expect("index")))
                .collect();
            assert_eq!(vertices, tile.vertices);
            assert_eq!(triangles, tile.triangles);
            assert!((signed_volume(&vertices, &triangles) - tile.volume()).abs() < 1e-12);
        }
        let names: Vec<&str> = tags(&model, "object").iter().map(|t| attribute(t, "name")).collect();
        assert_eq!(names, ["cube &lt;1&gt; &amp; &quot;friends&apos;", "box"]);
        let items: Vec<&str> = tags(&model, "item").iter().map(|t| attribute(t, "objectid")).collect();
        assert_eq!(items, ["1", "2"]);
    }

    #[test]
    fn escape_covers_the_xml_specials() {
        assert_eq!(escape("a&b<c>d\"e'f"), "a&amp;b&lt;c&gt;d&quot;e&apos;f");
        assert_eq!(escape("tile_0"), "tile_0");
    }
}
