"""Golden-image harness for render tests (and for users' own scenes).

    def test_fox(golden, render):
        golden.check(render(...))            # golden file: tests/golden/test_fox.png

- The golden is named after the test (``request.node.name``, parameters
  included; ``check(image, suffix="w05")`` for several images per test).
- On a mismatch the wrong image, the golden and a diff image
  (expected | actual | difference) are saved under ``tests/_failures/`` and
  the test fails with the numbers (see morphplayer.render.golden for the
  tolerance and why).
- ``pytest --update-goldens`` (or ``MORPHPLAYER_UPDATE_GOLDENS=1``) writes
  the images as the new goldens instead of comparing.
- A missing golden fails (it never passes silently): run with
  ``--update-goldens`` once, look at the image, commit it.
"""
from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np
import pytest

from morphplayer.render.golden import DEFAULT_TOLERANCE, Tolerance, compare_images, diff_image, save_png

TESTS = Path(__file__).resolve().parents[1]
GOLDEN_DIR = TESTS / "golden"
FAILURE_DIR = TESTS / "_failures"


def golden_name(node_name: str, suffix: str | None = None) -> str:
    base = re.sub(r"[^A-Za-z0-9_.-]+", "_", node_name).strip("_")
    return f"{base}_{suffix}" if suffix else base


class Golden:
    def __init__(self, node_name: str, update: bool, golden_dir: Path = GOLDEN_DIR,
                 failure_dir: Path = FAILURE_DIR):
        self.node_name = node_name
        self.update = update
        self.golden_dir = Path(golden_dir)
        self.failure_dir = Path(failure_dir)

    def path(self, suffix: str | None = None) -> Path:
        return self.golden_dir / f"{golden_name(self.node_name, suffix)}.png"

    def compare(self, image: np.ndarray, suffix: str | None = None, tol: Tolerance = DEFAULT_TOLERANCE):
        """Comparison with the stored golden (None if there is none yet)."""
        from morphplayer.render.golden import load_png
        p = self.path(suffix)
        if not p.exists():
            return None
        return compare_images(image, load_png(p), tol)

    def check(self, image: np.ndarray, suffix: str | None = None, tol: Tolerance = DEFAULT_TOLERANCE) -> None:
        """Compare ``image (H, W, 3)`` uint8 with the golden; fail with files
        under tests/_failures/ on a mismatch."""
        from morphplayer.render.golden import load_png
        p = self.path(suffix)
        if self.update:
            save_png(p, image)
            return
        if not p.exists():
            pytest.fail(f"no golden image {p.relative_to(TESTS.parent)}; run pytest --update-goldens "
                        f"and look at it before committing", pytrace=False)
        expected = load_png(p)
        c = compare_images(image, expected, tol)
        if not c.ok:
            stem = golden_name(self.node_name, suffix)
            save_png(self.failure_dir / f"{stem}.actual.png", image)
            save_png(self.failure_dir / f"{stem}.expected.png", expected)
            save_png(self.failure_dir / f"{stem}.diff.png", diff_image(image, expected))
            pytest.fail(f"image differs from {p.name}: {c.message}; wrong image and diff in "
                        f"{self.failure_dir.relative_to(TESTS.parent)}/{stem}.*.png", pytrace=False)


def update_requested(config) -> bool:
    try:
        opt = config.getoption("--update-goldens")
    except ValueError:
        opt = False
    return bool(opt) or os.environ.get("MORPHPLAYER_UPDATE_GOLDENS", "") not in ("", "0")
