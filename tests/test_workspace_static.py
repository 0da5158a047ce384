"""The page's files: three.js vendored at the pinned version with its licence and sums,
nothing fetched from the network, one ES module per concern."""

from __future__ import annotations

import hashlib
import re
from pathlib import Path

from vrteach.workspace.server import STATIC

ROOT = Path(__file__).resolve().parent.parent
VENDOR = STATIC / "vendor" / "three"


def test_vendored_three_matches_its_checksums() -> None:
    lines = (VENDOR / "SHA256SUMS").read_text("utf-8").splitlines()
    names = []
    for line in lines:
        digest, name = line.split("  ", 1)
        names.append(name)
        assert hashlib.sha256((VENDOR / name).read_bytes()).hexdigest() == digest, name
    assert sorted(names) == sorted(p.name for p in VENDOR.iterdir() if p.name != "SHA256SUMS")
    assert {"LICENSE", "three.module.min.js", "three.core.min.js", "OrbitControls.js"} <= set(names)


def test_pinned_version_is_the_makefiles() -> None:
    makefile = (ROOT / "Makefile").read_text("utf-8")
    pinned = re.search(r"^THREE_VERSION := (\S+)$", makefile, re.M)
    assert pinned is not None
    assert (VENDOR / "VERSION").read_text("utf-8").strip() == pinned.group(1)
    assert "The MIT License" in (VENDOR / "LICENSE").read_text("utf-8")


def test_page_loads_nothing_from_the_network() -> None:
    for path in STATIC.glob("*.*"):
        text = path.read_text("utf-8")
        assert not re.search(r"(src|href|from|import)\s*[=(]?\s*[\"']https?://", text), path.name
        assert "cdn" not in text.lower(), path.name
    page = (STATIC / "index.html").read_text("utf-8")
    assert '"three": "/static/vendor/three/three.module.min.js"' in page


def test_one_module_per_concern() -> None:
    modules = sorted(p.name for p in STATIC.glob("*.js"))
    assert {"app.js", "operator.js", "protocol.js", "scene.js", "twin.js"} <= set(modules)
    for name in modules:
        text = (STATIC / name).read_text("utf-8")
        assert text.startswith("//"), f"{name}: a comment saying what the module is for"
