"""The gallery (docs/gallery, rendered by docs/gallery/render.py) shows every preset of the
kernel, and the README shows every picture: a preset added without a picture fails here."""

import struct
from pathlib import Path

import tessera

ROOT = Path(__file__).resolve().parents[2]
GALLERY = ROOT / "docs" / "gallery"


def png_size(path: Path) -> tuple[int, int]:
    data = path.read_bytes()[:24]
    assert data[:8] == b"\x89PNG\r\n\x1a\n", f"{path} is not a PNG"
    return struct.unpack(">II", data[16:24])


def test_every_preset_has_a_rendered_picture() -> None:
    names = [spec.name for spec in tessera.presets()]
    missing = [n for n in names if not (GALLERY / f"{n}.png").is_file()]
    assert not missing, f"no docs/gallery/<preset>.png for {missing}: run docs/gallery/render.py --only ..."
    for n in names:
        width, height = png_size(GALLERY / f"{n}.png")
        assert width >= 200 and height >= 100, (n, width, height)


def test_the_readme_shows_every_picture() -> None:
    readme = (ROOT / "README.md").read_text()
    for spec in tessera.presets():
        assert f'src="docs/gallery/{spec.name}.png"' in readme, spec.name
