"""How well can ANY R x R map, read bilinearly, give back the body's vertices?

A bilinear read is linear in the texel values, so the best map for a set of points (the
smallest worst-case error per axis) is a linear programme. This script solves two:

1. the vertices alone, over every texel they touch: what a map fitted only to the vertices
   could reach, and what it then reads between them;
2. the vertices and points on the surface between them (six inside each triangle, three on
   each edge) whose reads fall in a window of texels around one of the worst vertices of the
   rasterized map. Every other point is dropped and every texel is free, so the optimum is a
   lower bound for the whole map: no map whose reads stay on the surface does better there. A
   per-axis optimum over 1 mm means no such map meets 1 mm (Euclidean).

Input: the folder written by
    cargo run --release --example position_map_dump -- --out DIR
Run:  python3 docs/position_map_bound.py DIR [R]   (numpy and scipy; HiGHS ships with scipy)
Figures and their date are in BENCHMARKS.md ("Position map read-back").
"""

import sys

import numpy as np
import scipy.sparse as sp
from scipy.optimize import linprog

folder = sys.argv[1]
R = int(sys.argv[2]) if len(sys.argv) > 2 else 256
verts = np.loadtxt(f"{folder}/vertices.txt")
tris = np.loadtxt(f"{folder}/triangles.txt")
texels = np.loadtxt(f"{folder}/map.txt")
coverage, S = texels[:, 0], texels[:, 1:4]


def bilinear(uv):
    """Rows of bilinear weights over the R*R texels (the read of `sample_bilinear`)."""
    t = np.clip(np.stack([uv[:, 0] * R - 0.5, (1 - uv[:, 1]) * R - 0.5], 1), 0, R - 1)
    c = np.floor(t).astype(int)
    f = t - c
    x1, y1 = np.minimum(c[:, 0] + 1, R - 1), np.minimum(c[:, 1] + 1, R - 1)
    fx, fy = f[:, 0], f[:, 1]
    cols = np.stack([c[:, 1] * R + c[:, 0], c[:, 1] * R + x1, y1 * R + c[:, 0], y1 * R + x1], 1)
    w = np.stack([(1 - fx) * (1 - fy), fx * (1 - fy), (1 - fx) * fy, fx * fy], 1)
    rows = np.repeat(np.arange(len(uv)), 4)
    return sp.csr_matrix((w.ravel(), (rows, cols.ravel())), shape=(len(uv), R * R))


def surface_points(seed):
    """Points inside and on the edges of every chart triangle: (square UVs, positions)."""
    rng = np.random.default_rng(seed)
    uv, xyz = [], []
    for _ in range(6):
        b = rng.dirichlet([1.5, 1.5, 1.5], len(tris))
        uv.append(sum(b[:, k : k + 1] * tris[:, 2 * k : 2 * k + 2] for k in range(3)))
        xyz.append(sum(b[:, k : k + 1] * tris[:, 6 + 3 * k : 9 + 3 * k] for k in range(3)))
    for i, j in [(0, 1), (1, 2), (2, 0)]:
        for a in (0.25, 0.5, 0.75):
            uv.append((1 - a) * tris[:, 2 * i : 2 * i + 2] + a * tris[:, 2 * j : 2 * j + 2])
            xyz.append((1 - a) * tris[:, 6 + 3 * i : 9 + 3 * i] + a * tris[:, 6 + 3 * j : 9 + 3 * j])
    uv, xyz = np.concatenate(uv), np.concatenate(xyz)
    B = bilinear(uv)
    on_body = np.asarray(B @ (coverage == 1).astype(float)).ravel() > 0.999
    return B[on_body], xyz[on_body]


def minimax(A, targets):
    """Per axis: texel values minimising max |A c - target|; returns (values, optimum)."""
    m, n = A.shape
    ones = sp.csr_matrix(np.ones((m, 1)))
    lhs = sp.vstack([sp.hstack([A, -ones]), sp.hstack([-A, -ones])]).tocsr()
    cost = np.zeros(n + 1)
    cost[-1] = 1
    values, optimum = np.zeros((n, 3)), []
    for axis in range(3):
        rhs = np.concatenate([targets[:, axis], -targets[:, axis]])
        r = linprog(cost, A_ub=lhs, b_ub=rhs, bounds=[(None, None)] * n + [(0, None)], method="highs")
        if not r.success:
            raise RuntimeError(r.message)
        values[:, axis], optimum = r.x[:n], optimum + [r.x[-1]]
    return values, np.array(optimum)


def mm(x):
    return f"{x * 1e3:.2f}"


Bv, P = bilinear(verts[:, 1:3]), verts[:, 3:6]
Bs, Q = surface_points(0)
err_v = np.linalg.norm(Bv @ S - P, axis=1)
err_s = np.linalg.norm(Bs @ S - Q, axis=1)
print(f"{len(P)} vertices, {len(Q)} surface points, R = {R}")
print(f"rasterized map: vertices max {mm(err_v.max())} p99 {mm(np.quantile(err_v, 0.99))} mm; "
      f"surface max {mm(err_s.max())} p99 {mm(np.quantile(err_s, 0.99))} mm")

cols = np.unique(Bv.indices)
values, opt = minimax(Bv[:, cols], P)
M = S.copy()
M[cols] = values
fit_v = np.linalg.norm(Bv @ M - P, axis=1)
fit_s = np.linalg.norm(Bs @ M - Q, axis=1)
print(f"fitted to the vertices alone: per-axis optimum {', '.join(mm(o) for o in opt)} mm; "
      f"vertices max {mm(fit_v.max())} mm; surface between them max {mm(fit_s.max())} "
      f"p99 {mm(np.quantile(fit_s, 0.99))} mm")

A_all = sp.vstack([Bv, Bs]).tocsr()
T_all = np.concatenate([P, Q])
for rank, v in enumerate(np.argsort(-err_v)[:6]):
    first = Bv.indices[Bv.indptr[v]]
    cx, cy = first % R, first // R
    for radius in (4, 7, 10):
        free = np.array([y * R + x for y in range(cy - radius, cy + radius + 2)
                         for x in range(cx - radius, cx + radius + 2)
                         if 0 <= x < R and 0 <= y < R and coverage[y * R + x] != 0])
        # Only the points read entirely from the window: dropping the others and leaving
        # every texel free relaxes the whole problem, so this optimum bounds it from below.
        inside = np.asarray(A_all[:, free].sum(1)).ravel() > 1 - 1e-9
        rows = inside & (np.diff(A_all.indptr) > 0)
        A, T = A_all[rows], T_all[rows]
        _, opt = minimax(A[:, free], T)
        n_v = int(rows[: len(P)].sum())
        print(f"worst vertex {rank} ({mm(err_v[v])} mm rasterized), {len(free)} texels around it, "
              f"{n_v} vertices + {len(T) - n_v} surface points: best per-axis max "
              f"{', '.join(mm(o) for o in opt)} mm")
