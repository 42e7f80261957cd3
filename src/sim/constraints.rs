//! XPBD constraints. Each `solve` takes the positions, inverse masses, the substep's
//! `alpha_tilde = compliance / dt²` and the constraint's accumulated multiplier, and moves the
//! positions by `Δx = -w ∇C Δλ`, `Δλ = (-C - α̃ λ) / (Σ w |∇C|² + α̃)` (XPBD eq. 18).

use glam::Vec3;

/// Distance between two particles (stretch, shear, and the bending of wing pairs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Distance {
    /// Particles.
    pub a: u32,
    /// Particles.
    pub b: u32,
    /// Rest length.
    pub rest: f32,
    /// Compliance, inverse stiffness (m/N); 0 is rigid.
    pub compliance: f32,
}

/// Dihedral-angle bending across the edge (c, d) shared by triangles (a, c, d) and (b, d, c).
/// The signed angle and its gradient follow Bridson et al. 2003 ("Simulation of clothing with
/// folds and wrinkles"), which stay well defined when the hinge is flat, unlike `acos` forms.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dihedral {
    /// Wing particle of the first triangle.
    pub a: u32,
    /// Wing particle of the second triangle.
    pub b: u32,
    /// Edge particle.
    pub c: u32,
    /// Edge particle.
    pub d: u32,
    /// Rest angle, radians (0 for a flat hinge).
    pub rest: f32,
    /// Compliance (1/(N·m)).
    pub compliance: f32,
}

/// Signed dihedral angle of the hinge and its gradient for (a, b, c, d).
pub fn dihedral_angle(xa: Vec3, xb: Vec3, xc: Vec3, xd: Vec3) -> Option<(f32, [Vec3; 4])> {
    let e = xd - xc;
    let el = e.length();
    let n1 = (xa - xc).cross(xa - xd);
    let n2 = (xb - xd).cross(xb - xc);
    let (l1, l2) = (n1.length_squared(), n2.length_squared());
    if el < 1e-9 || l1 < 1e-18 || l2 < 1e-18 {
        return None;
    }
    let (m1, m2) = (n1 / l1.sqrt(), n2 / l2.sqrt());
    let theta = (m2.cross(m1).dot(e / el)).atan2(m1.dot(m2));
    let (g1, g2) = (n1 / l1, n2 / l2);
    let ga = g1 * el;
    let gb = g2 * el;
    let gc = g1 * ((xa - xd).dot(e) / el) + g2 * ((xb - xd).dot(e) / el);
    let gd = -(g1 * ((xa - xc).dot(e) / el)) - g2 * ((xb - xc).dot(e) / el);
    Some((theta, [ga, gb, gc, gd]))
}

/// A particle held near a target (waistbands, collars, straps follow their body points).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Attachment {
    /// Particle.
    pub v: u32,
    /// Target position (moved by the caller each frame).
    pub target: Vec3,
    /// Compliance; 0 pins it.
    pub compliance: f32,
}

/// A long-range attachment (Kim et al. 2012): particle `v` may not be further than `max` from
/// its anchor, so a garment cannot slide off however fast the body moves.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LongRange {
    /// Particle.
    pub v: u32,
    /// Index of the attachment it hangs from.
    pub anchor: u32,
    /// Largest allowed distance.
    pub max: f32,
}

/// The correction of one distance constraint: `(Δλ, Δx_a, Δx_b)`, without applying it.
pub fn distance_step(
    c: &Distance,
    x: &[Vec3],
    w: &[f32],
    alpha_tilde: f32,
    lambda: f32,
) -> Option<(f32, [Vec3; 2])> {
    let (a, b) = (c.a as usize, c.b as usize);
    let wsum = w[a] + w[b];
    let d = x[a] - x[b];
    let len = d.length();
    if wsum == 0.0 || len < 1e-12 {
        return None;
    }
    let n = d / len;
    let dl = (-(len - c.rest) - alpha_tilde * lambda) / (wsum + alpha_tilde);
    Some((dl, [n * (w[a] * dl), -n * (w[b] * dl)]))
}

/// The correction of one dihedral constraint: `(Δλ, Δx for a, b, c, d)`, without applying it.
pub fn dihedral_step(
    c: &Dihedral,
    x: &[Vec3],
    w: &[f32],
    alpha_tilde: f32,
    lambda: f32,
) -> Option<(f32, [Vec3; 4])> {
    let idx = [c.a as usize, c.b as usize, c.c as usize, c.d as usize];
    let (theta, grad) = dihedral_angle(x[idx[0]], x[idx[1]], x[idx[2]], x[idx[3]])?;
    let denom: f32 = (0..4).map(|k| w[idx[k]] * grad[k].length_squared()).sum();
    if denom < 1e-12 {
        return None;
    }
    // Wrap the error into (-π, π] so a hinge never takes the long way round.
    let mut cval = theta - c.rest;
    if cval > std::f32::consts::PI {
        cval -= std::f32::consts::TAU;
    } else if cval < -std::f32::consts::PI {
        cval += std::f32::consts::TAU;
    }
    let dl = (-cval - alpha_tilde * lambda) / (denom + alpha_tilde);
    Some((dl, std::array::from_fn(|k| grad[k] * (w[idx[k]] * dl))))
}

/// Solves one attachment.
pub fn solve_attachment(
    c: &Attachment,
    x: &mut [Vec3],
    w: &[f32],
    alpha_tilde: f32,
    lambda: &mut f32,
) {
    let v = c.v as usize;
    if w[v] == 0.0 {
        return;
    }
    let d = x[v] - c.target;
    let len = d.length();
    if len < 1e-12 {
        return;
    }
    let dl = (-len - alpha_tilde * *lambda) / (w[v] + alpha_tilde);
    *lambda += dl;
    x[v] += d / len * (w[v] * dl);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Solves one distance constraint.
    fn solve_distance(c: &Distance, x: &mut [Vec3], w: &[f32], alpha_tilde: f32, lambda: &mut f32) {
        if let Some((dl, [da, db])) = distance_step(c, x, w, alpha_tilde, *lambda) {
            *lambda += dl;
            x[c.a as usize] += da;
            x[c.b as usize] += db;
        }
    }

    /// Solves one dihedral bending constraint.
    fn solve_dihedral(c: &Dihedral, x: &mut [Vec3], w: &[f32], alpha_tilde: f32, lambda: &mut f32) {
        if let Some((dl, dx)) = dihedral_step(c, x, w, alpha_tilde, *lambda) {
            *lambda += dl;
            for (k, v) in [c.a, c.b, c.c, c.d].into_iter().enumerate() {
                x[v as usize] += dx[k];
            }
        }
    }

    #[test]
    fn rigid_distance_is_met_in_one_step() {
        let mut x = vec![Vec3::ZERO, Vec3::new(2.0, 0.0, 0.0)];
        let mut l = 0.0;
        solve_distance(
            &Distance {
                a: 0,
                b: 1,
                rest: 1.0,
                compliance: 0.0,
            },
            &mut x,
            &[1.0, 1.0],
            0.0,
            &mut l,
        );
        assert!((x[0].distance(x[1]) - 1.0).abs() < 1e-6);
        assert!((x[0].x - 0.5).abs() < 1e-6, "equal masses move equally");
    }

    #[test]
    fn dihedral_gradient_matches_finite_differences() {
        let x = [
            Vec3::new(0.3, 1.0, 0.2),
            Vec3::new(0.6, -0.8, 0.5),
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.1, -0.1),
        ];
        let (_, grad) = dihedral_angle(x[0], x[1], x[2], x[3]).unwrap();
        let h = 1e-3;
        for k in 0..4 {
            for axis in 0..3 {
                let (mut y, mut z) = (x, x);
                y[k][axis] += h;
                z[k][axis] -= h;
                let (t1, _) = dihedral_angle(y[0], y[1], y[2], y[3]).unwrap();
                let (t0, _) = dihedral_angle(z[0], z[1], z[2], z[3]).unwrap();
                let fd = (t1 - t0) / (2.0 * h);
                assert!(
                    (fd - grad[k][axis]).abs() < 2e-3,
                    "vertex {k} axis {axis}: {fd} vs {}",
                    grad[k][axis]
                );
            }
        }
    }

    #[test]
    fn dihedral_unfolds_a_hinge_to_flat() {
        // Wings on opposite sides of the edge (0,0,0)-(1,0,0), folded 90 degrees; rest flat.
        let mut x = vec![
            Vec3::new(0.5, 1.0, 0.0),
            Vec3::new(0.5, 0.0, 1.0),
            Vec3::ZERO,
            Vec3::X,
        ];
        let flat = dihedral_angle(
            Vec3::new(0.5, 1.0, 0.0),
            Vec3::new(0.5, -1.0, 0.0),
            Vec3::ZERO,
            Vec3::X,
        )
        .unwrap()
        .0;
        assert!(flat.abs() < 1e-5, "a flat hinge has angle 0, got {flat}");
        let w = [1.0, 1.0, 0.0, 0.0];
        let c = Dihedral {
            a: 0,
            b: 1,
            c: 2,
            d: 3,
            rest: 0.0,
            compliance: 0.0,
        };
        for _ in 0..100 {
            let mut l = 0.0;
            solve_dihedral(&c, &mut x, &w, 0.0, &mut l);
        }
        let t = dihedral_angle(x[0], x[1], x[2], x[3]).unwrap().0;
        assert!(t.abs() < 1e-3, "angle {t}");
    }
}
