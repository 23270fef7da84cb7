"""Fast paths of the generator against the plain computations they replace."""

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from lmpdem.clumps import CuboidCutGenerator
from lmpdem.clumps.geometry import clip_polytope, halfspace_polytope, passage_size


def _cuboid(a, h):
    signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    inc = np.array([[0 if x > 0 else 1, 2 if y > 0 else 3, 4 if z > 0 else 5]
                    for x, y, z in signs])
    normals = [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]]
    return signs * [a, a, h], inc, [np.array(n, float) for n in normals], [a, a, a, a, h, h]


def test_clip_matches_halfspace_intersection():
    rng = np.random.default_rng(4)
    for _ in range(30):
        v, inc, normals, offsets = _cuboid(1.0, rng.uniform(0.3, 1.0))
        for _ in range(rng.integers(1, 7)):
            n = rng.normal(size=3)
            n /= np.linalg.norm(n)
            o = rng.uniform(0.3, 0.9)
            got = clip_polytope(v, inc, n, o, len(normals))
            if got is None:
                continue
            normals.append(n)
            offsets.append(o)
            v, inc = got
        ref = halfspace_polytope(np.array(normals), np.array(offsets), np.zeros(3))
        assert ConvexHull(v).volume == pytest.approx(ConvexHull(ref).volume, rel=1e-12)
        # same vertex set
        d = np.linalg.norm(v[:, None] - ref[None], axis=2)
        assert d.min(axis=1).max() < 1e-12 and d.min(axis=0).max() < 1e-12


@pytest.mark.parametrize("sieve", [4.75, 19.0])
def test_column_fill_matches_brute_force(sieve):
    g = CuboidCutGenerator(sieve, seed=2)
    for c in g.generate(5):
        v = c.solid_vertices
        pts, ends = g.recipe.fill(v)
        # brute force: the full lattice against every face
        lo, hi = v.min(0), v.max(0)
        axes = []
        for k in range(3):
            n = int(np.floor((hi[k] - lo[k] - 2 * g.inset) / g.r_e + 1e-9)) + 1
            axes.append(0.5 * (lo[k] + hi[k]) + (np.arange(n) - 0.5 * (n - 1)) * g.r_e)
        grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
        eq = ConvexHull(v).equations
        inside = (grid @ eq[:, :3].T + eq[:, 3]).max(axis=1) <= -g.inset + 1e-9 * g.r_e
        assert np.array_equal(pts, grid[inside])
        assert np.allclose(pts, c.centres)  # the clump's own spheres (same frame)
        assert passage_size(ends, pad=g.r_e) == pytest.approx(c.passage_size(), rel=1e-12)
