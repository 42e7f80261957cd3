//! Closest point on a triangle (Ericson, Real-Time Collision Detection, 5.1.5).

use glam::Vec3;

/// The point of triangle `abc` closest to `p`, as barycentric weights `(wa, wb, wc)`.
pub fn closest_point_on_triangle(p: Vec3, a: Vec3, b: Vec3, c: Vec3) -> Vec3 {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return Vec3::X;
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return Vec3::Y;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return Vec3::new(1.0 - v, v, 0.0);
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return Vec3::Z;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return Vec3::new(1.0 - w, 0.0, w);
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return Vec3::new(0.0, 1.0 - w, w);
    }
    let denom = 1.0 / (va + vb + vc);
    let (v, w) = (vb * denom, vc * denom);
    Vec3::new(1.0 - v - w, v, w)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn regions_of_a_right_triangle() {
        let (a, b, c) = (Vec3::ZERO, Vec3::X, Vec3::Y);
        let at = |p: Vec3| {
            let w = closest_point_on_triangle(p, a, b, c);
            a * w.x + b * w.y + c * w.z
        };
        assert_eq!(at(Vec3::new(-1.0, -1.0, 0.5)), a);
        assert_eq!(at(Vec3::new(2.0, -0.5, 0.0)), b);
        assert!(at(Vec3::new(0.5, -1.0, 3.0)).distance(Vec3::new(0.5, 0.0, 0.0)) < 1e-6);
        assert!(at(Vec3::new(0.2, 0.3, -2.0)).distance(Vec3::new(0.2, 0.3, 0.0)) < 1e-6);
        assert!(at(Vec3::new(1.0, 1.0, 0.0)).distance(Vec3::new(0.5, 0.5, 0.0)) < 1e-6);
    }
}
