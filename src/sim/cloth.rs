//! The cloth: particles, constraints, and the XPBD substep loop.

use crate::sim::collider::Collider;
use crate::sim::color_constraints;
use crate::sim::constraints::{
    Attachment, Dihedral, Distance, LongRange, dihedral_angle, dihedral_step, distance_step,
    solve_attachment,
};
use crate::sim::contact_side::SurfaceSide;
use glam::Vec3;
use rayon::prelude::*;
use std::collections::HashMap;

/// Simulation settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClothParams {
    /// Gravity, m/s². Default: `(0, -9.81, 0)`.
    pub gravity: Vec3,
    /// Substeps a step. Default: `20`.
    pub substeps: usize,
    /// Constraint iterations a substep. Default: `1` (small steps beat many iterations).
    pub iterations: usize,
    /// Velocity damping, 1/s. Default: `0.5`.
    pub damping: f32,
    /// Collision thickness, m. Default: `0.003`.
    pub thickness: f32,
    /// Coulomb friction coefficient against colliders. Default: `0.3`.
    pub friction: f32,
    /// Solve each constraint colour on rayon's pool. The result is identical either way.
    /// Default: `false`, since most callers already run many simulations at once on a pool (the
    /// dataset's jobs, the runtime's bodies) and must not start rayon work inside it; a single
    /// simulation (`deepcloth sim`) turns it on.
    pub parallel: bool,
    /// Each particle keeps the body point it was last outside of and, found behind it with the
    /// closest surface facing the other way, goes back out on that side instead of through the
    /// limb (`contact_side.rs`). Default: `false`, the closest-point push alone, which every
    /// dataset and model so far was made with.
    pub keep_sides: bool,
}

/// Maps `f` over a colour, on rayon's pool when `parallel` and the colour is big enough to pay
/// for the dispatch.
fn par_map<T: Send>(color: &[u32], parallel: bool, f: impl Fn(u32) -> T + Sync + Send) -> Vec<T> {
    if parallel && color.len() >= 1024 {
        color
            .par_iter()
            .with_min_len(128)
            .map(|&ci| f(ci))
            .collect()
    } else {
        color.iter().map(|&ci| f(ci)).collect()
    }
}

impl Default for ClothParams {
    fn default() -> Self {
        ClothParams {
            gravity: Vec3::new(0.0, -9.81, 0.0),
            substeps: 20,
            iterations: 1,
            damping: 0.5,
            thickness: 0.003,
            friction: 0.3,
            parallel: false,
            keep_sides: false,
        }
    }
}

/// A cloth (or chain) and its state.
#[derive(Debug, Clone, Default)]
pub struct Cloth {
    /// Positions.
    pub x: Vec<Vec3>,
    /// Velocities.
    pub v: Vec<Vec3>,
    /// Inverse masses (0 pins a particle).
    pub inv_mass: Vec<f32>,
    /// Stretch (and shear) constraints.
    pub distances: Vec<Distance>,
    /// Bending constraints.
    pub bends: Vec<Dihedral>,
    /// Attachments to moving targets.
    pub attachments: Vec<Attachment>,
    /// Long-range attachments.
    pub long_range: Vec<LongRange>,
    /// Per particle and collider (particle-major), the surface point it was last outside of
    /// ([`Collider::resolve_from_side`]), kept when [`ClothParams::keep_sides`]; made at the
    /// first step, and again when the number of colliders changes.
    pub sides: Vec<Option<SurfaceSide>>,
}

impl Cloth {
    /// A cloth over a triangle mesh: a particle a vertex with mass from its share of the area
    /// times `density` (kg/m²), a distance constraint an edge, a bending constraint an
    /// interior edge. `bend_stiffness` (N·m) is the fabric's; each hinge gets the discrete
    /// shells weight (Grinspun et al. 2003), compliance = (A1 + A2) / (3 k |e|²), so that small
    /// triangles are not stiffer than large ones.
    pub fn from_mesh(
        positions: &[Vec3],
        triangles: &[[u32; 3]],
        density: f32,
        stretch_compliance: f32,
        bend_stiffness: f32,
    ) -> Self {
        let n = positions.len();
        let mut mass = vec![0f32; n];
        let mut edges: HashMap<(u32, u32), (Vec<u32>, f32)> = HashMap::new();
        for t in triangles {
            let [a, b, c] = t.map(|i| positions[i as usize]);
            let area = 0.5 * (b - a).cross(c - a).length();
            for k in 0..3 {
                mass[t[k] as usize] += density * area / 3.0;
                let (i, j) = (t[k], t[(k + 1) % 3]);
                let e = edges.entry((i.min(j), i.max(j))).or_default();
                e.0.push(t[(k + 2) % 3]);
                e.1 += area;
            }
        }
        let mut keys: Vec<_> = edges.keys().copied().collect();
        keys.sort_unstable(); // deterministic constraint order
        let mut distances = Vec::new();
        let mut bends = Vec::new();
        for (i, j) in keys {
            let (c, d) = (i, j);
            distances.push(Distance {
                a: c,
                b: d,
                rest: positions[c as usize].distance(positions[d as usize]),
                compliance: stretch_compliance,
            });
            let (wings, area) = &edges[&(i, j)];
            if let [wa, wb] = wings[..] {
                let p = |v: u32| positions[v as usize];
                if let Some((rest, _)) = dihedral_angle(p(wa), p(wb), p(c), p(d)) {
                    let e2 = p(c).distance_squared(p(d)).max(1e-12);
                    let compliance = area / (3.0 * bend_stiffness.max(1e-12) * e2);
                    bends.push(Dihedral {
                        a: wa,
                        b: wb,
                        c,
                        d,
                        rest,
                        compliance,
                    });
                }
            }
        }
        Cloth {
            x: positions.to_vec(),
            v: vec![Vec3::ZERO; n],
            inv_mass: mass
                .iter()
                .map(|&m| if m > 0.0 { 1.0 / m } else { 0.0 })
                .collect(),
            distances,
            bends,
            attachments: Vec::new(),
            long_range: Vec::new(),
            sides: Vec::new(),
        }
    }

    /// Pins particle `i` where it is.
    pub fn pin(&mut self, i: usize) {
        self.inv_mass[i] = 0.0;
    }

    /// Advances by `dt` seconds in `params.substeps` substeps, keeping particles outside
    /// `colliders`. Deterministic: constraints are solved in a fixed order (Gauss-Seidel).
    pub fn step(&mut self, dt: f32, params: &ClothParams, colliders: &[&dyn Collider]) {
        let h = dt / params.substeps.max(1) as f32;
        let n = self.x.len();
        let mut p = vec![Vec3::ZERO; n];
        let mut lambda_d = vec![0f32; self.distances.len()];
        let mut lambda_b = vec![0f32; self.bends.len()];
        let mut lambda_a = vec![0f32; self.attachments.len()];
        let mut contact = vec![None::<Vec3>; n];
        let k = colliders.len();
        if self.sides.len() != n * k {
            self.sides = vec![None; n * k];
        }
        // Constraints of a colour share no particle: solving them from the same positions is
        // solving them one after another, so the result is the same on any number of threads.
        let distance_colors = color_constraints(
            self.distances
                .iter()
                .map(|d| [d.a, d.b])
                .collect::<Vec<_>>()
                .iter()
                .map(|a| &a[..]),
            n,
        );
        let bend_colors = color_constraints(
            self.bends
                .iter()
                .map(|b| [b.a, b.b, b.c, b.d])
                .collect::<Vec<_>>()
                .iter()
                .map(|a| &a[..]),
            n,
        );
        for _ in 0..params.substeps.max(1) {
            let keep = (1.0 - params.damping * h).max(0.0);
            for (((pi, xi), vi), w) in p
                .iter_mut()
                .zip(&self.x)
                .zip(&mut self.v)
                .zip(&self.inv_mass)
            {
                if *w > 0.0 {
                    *vi = (*vi + params.gravity * h) * keep;
                }
                *pi = *xi + *vi * h;
            }
            lambda_d.iter_mut().for_each(|l| *l = 0.0);
            lambda_b.iter_mut().for_each(|l| *l = 0.0);
            lambda_a.iter_mut().for_each(|l| *l = 0.0);
            let h2 = h * h;
            let iterations = params.iterations.max(1);
            for it in 0..iterations {
                let w = &self.inv_mass;
                for color in &distance_colors {
                    let steps: Vec<_> = par_map(color, params.parallel, |ci| {
                        let c = &self.distances[ci as usize];
                        distance_step(c, &p, w, c.compliance / h2, lambda_d[ci as usize])
                    });
                    for (&ci, s) in color.iter().zip(steps) {
                        if let Some((dl, [da, db])) = s {
                            let c = &self.distances[ci as usize];
                            lambda_d[ci as usize] += dl;
                            p[c.a as usize] += da;
                            p[c.b as usize] += db;
                        }
                    }
                }
                for color in &bend_colors {
                    let steps: Vec<_> = par_map(color, params.parallel, |ci| {
                        let c = &self.bends[ci as usize];
                        dihedral_step(c, &p, w, c.compliance / h2, lambda_b[ci as usize])
                    });
                    for (&ci, s) in color.iter().zip(steps) {
                        if let Some((dl, dx)) = s {
                            let c = &self.bends[ci as usize];
                            lambda_b[ci as usize] += dl;
                            for (k, v) in [c.a, c.b, c.c, c.d].into_iter().enumerate() {
                                p[v as usize] += dx[k];
                            }
                        }
                    }
                }
                for (c, l) in self.attachments.iter().zip(&mut lambda_a) {
                    solve_attachment(c, &mut p, &self.inv_mass, c.compliance / h2, l);
                }
                for lr in &self.long_range {
                    let (i, anchor) = (lr.v as usize, self.attachments[lr.anchor as usize].target);
                    let d = p[i] - anchor;
                    if d.length() > lr.max && self.inv_mass[i] > 0.0 {
                        p[i] = anchor + d.normalize() * lr.max;
                    }
                }
                // Contacts are projected once a substep, after the last constraint iteration:
                // inside every iteration, contacts and constraints fight and skin-tight cloth
                // keeps 20-30 % more stretch (measured on the real outfits), for a body query
                // an iteration. Collisions touch one particle each: resolved in parallel.
                if it + 1 < iterations {
                    continue;
                }
                let x_prev = &self.x;
                let inv_mass = &self.inv_mass;
                let resolve = |i: usize, pi: Vec3, sides: &mut [Option<SurfaceSide>]| {
                    if inv_mass[i] == 0.0 {
                        return (pi, None);
                    }
                    let (mut pi, mut hit) = (pi, None);
                    for (col, side) in colliders.iter().zip(sides) {
                        let found = if params.keep_sides {
                            col.resolve_from_side(pi, params.thickness, side)
                        } else {
                            col.resolve(pi, params.thickness)
                        };
                        if let Some((q, normal)) = found {
                            // Position-level Coulomb friction (Macklin et al. 2014): the
                            // tangential motion this substep is cancelled up to mu times the
                            // penetration depth, so resting cloth stays put.
                            let depth = q.distance(pi);
                            let moved = q - x_prev[i];
                            let tangential = moved - normal * moved.dot(normal);
                            let t = tangential.length();
                            let cancel = if t <= params.friction * depth {
                                1.0
                            } else {
                                params.friction * depth / t
                            };
                            pi = q - tangential * cancel;
                            hit = Some(normal);
                        }
                    }
                    (pi, hit)
                };
                if !colliders.is_empty() {
                    let sides = &mut self.sides;
                    let resolved: Vec<(Vec3, Option<Vec3>)> = if params.parallel && n >= 2048 {
                        p.par_iter()
                            .zip(sides.par_chunks_mut(k))
                            .enumerate()
                            .with_min_len(256)
                            .map(|(i, (&pi, s))| resolve(i, pi, s))
                            .collect()
                    } else {
                        p.iter()
                            .zip(sides.chunks_mut(k))
                            .enumerate()
                            .map(|(i, (&pi, s))| resolve(i, pi, s))
                            .collect()
                    };
                    for (i, (pi, hit)) in resolved.into_iter().enumerate() {
                        p[i] = pi;
                        contact[i] = hit;
                    }
                }
            }
            for i in 0..n {
                let mut v = (p[i] - self.x[i]) / h;
                if let Some(normal) = contact[i] {
                    // Coulomb friction on the tangential velocity of a particle in contact.
                    // Inelastic contact: the push-out must not turn into outward velocity (that
                    // makes resting cloth jitter), and friction slows the tangential part.
                    let vt = v - normal * v.dot(normal);
                    let dv = (params.friction * params.gravity.length() * h).min(vt.length());
                    v = vt - vt.normalize_or_zero() * dv;
                }
                self.v[i] = v;
                self.x[i] = p[i];
            }
        }
    }
}

/// Kinetic plus gravitational potential energy (J), with masses from `inv_mass` (pinned
/// particles do not count) and heights along -`gravity`.
pub fn energy(cloth: &Cloth, gravity: Vec3) -> f64 {
    let up = -gravity.normalize_or_zero();
    let g = gravity.length() as f64;
    cloth
        .x
        .iter()
        .zip(&cloth.v)
        .zip(&cloth.inv_mass)
        .filter(|(_, w)| **w > 0.0)
        .map(|((x, v), w)| {
            let m = 1.0 / *w as f64;
            0.5 * m * v.length_squared() as f64 + m * g * x.dot(up) as f64
        })
        .sum()
}
