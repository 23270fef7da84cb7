"""`lmpdem clumps generate` writes a gallery picture beside its library (lmpdem.clumps.gallery)."""

from __future__ import annotations

import argparse

import cv2
import pytest

from lmpdem.clumps import cli
from lmpdem.clumps.gallery import write_gallery
from lmpdem.errors import InputError


def _parser():
    ap = argparse.ArgumentParser()
    cli.add_parser(ap.add_subparsers(dest="command"))
    return ap


def test_generate_writes_gallery(tmp_path, capsys):
    out = tmp_path / "lib"
    rc = cli.run(_parser().parse_args(["clumps", "generate", "--sieve", "9.5", "--count", "4",
                                       "--seed", "1", "--out", str(out), "--gallery", "3"]))
    assert rc == 0 and "gallery" in capsys.readouterr().out
    img = cv2.imread(str(out / "gallery.png"))
    assert img is not None and img.shape[1] > img.shape[0] > 100
    rc = cli.run(_parser().parse_args(["clumps", "generate", "--sieve", "9.5", "--count", "2",
                                       "--out", str(tmp_path / "lib0"), "--gallery", "0"]))
    assert rc == 0 and not (tmp_path / "lib0" / "gallery.png").exists()
    rc = cli.run(_parser().parse_args(["clumps", "generate", "--sieve", "9.5", "--count", "2",
                                       "--out", str(tmp_path / "bad"), "--gallery", "-1"]))
    assert rc == 2 and "--gallery = -1" in capsys.readouterr().err
    assert not (tmp_path / "bad").exists()


def test_gallery_needs_clumps(tmp_path):
    with pytest.raises(InputError, match="no clumps"):
        write_gallery([], tmp_path / "g.png")
