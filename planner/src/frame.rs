//! Canonical frames: the symmetries of a problem, used to show a network every instance
//! in one standard pose.
//!
//! The rover problem is invariant under rigid motions of the plane and under reordering
//! its obstacles; powered descent under rotations about the vertical. Moving an instance
//! to its canonical frame (start at the origin heading along +x; lander in the x-z plane)
//! and the solution back is exact: cost, constraint values and the Lagrangian are the
//! same in both frames (tested). A network that sees canonical instances learns a
//! function of fewer, better-scaled inputs, and never has to learn a rotation.
//!
//! Multipliers of planar vector rows (position and velocity residuals) rotate like the
//! residuals themselves, so `lambda^T g` is unchanged.

/// Most reorderable items (obstacles) a frame can hold.
pub const MAX_ORDERED: usize = 16;

/// A rotation about the vertical by `angle`, a planar translation to `origin`, an
/// optional reflection of the canonical y axis, and an order of the problem's
/// interchangeable items (world to canonical).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    /// Angle of the canonical x axis in the world frame, rad.
    pub angle: f64,
    cos: f64,
    sin: f64,
    /// World position of the canonical origin.
    pub origin: [f64; 2],
    /// Whether the canonical y axis is reflected (a left turn shown as a right one).
    pub mirror: bool,
    /// `order[k]` is the world index of canonical item `k`.
    order: [u8; MAX_ORDERED],
    len: usize,
}

impl Frame {
    /// The world frame itself.
    pub const IDENTITY: Frame =
        Frame { angle: 0.0, cos: 1.0, sin: 0.0, origin: [0.0; 2], mirror: false, order: [0; MAX_ORDERED], len: 0 };

    /// The frame at `origin` rotated by `angle`, items in their world order.
    pub fn new(angle: f64, origin: [f64; 2]) -> Self {
        Frame { angle, cos: angle.cos(), sin: angle.sin(), origin, ..Self::IDENTITY }
    }

    /// The same frame with its y axis reflected.
    pub fn mirrored(mut self) -> Self {
        self.mirror = !self.mirror;
        self
    }

    /// A quantity that changes sign under the reflection (a steering angle, the
    /// multiplier of a heading row): `-x` if mirrored. Its own inverse.
    pub fn signed(&self, x: f64) -> f64 {
        if self.mirror { -x } else { x }
    }

    /// Sets the order of the items: canonical item `k` is world item `order[k]`.
    ///
    /// # Panics
    /// If `order` holds more than [`MAX_ORDERED`] items or is not a permutation.
    pub fn with_order(mut self, order: &[usize]) -> Self {
        assert!(order.len() <= MAX_ORDERED, "at most {MAX_ORDERED} ordered items");
        let mut seen = [false; MAX_ORDERED];
        for (k, &i) in order.iter().enumerate() {
            assert!(i < order.len() && !seen[i], "not a permutation");
            seen[i] = true;
            self.order[k] = i as u8;
        }
        self.len = order.len();
        self
    }

    /// World index of canonical item `k` (the identity past the stored order).
    pub fn item(&self, k: usize) -> usize {
        if k < self.len { self.order[k] as usize } else { k }
    }

    /// Whether this is the identity (no rotation, no shift, items in order).
    pub fn is_identity(&self) -> bool {
        self.angle == 0.0 && self.origin == [0.0; 2] && !self.mirror && (0..self.len).all(|k| self.item(k) == k)
    }

    /// A world vector in canonical coordinates: `M R^T v` (`M` the reflection, if any).
    pub fn vector_in(&self, v: [f64; 2]) -> [f64; 2] {
        [self.cos * v[0] + self.sin * v[1], self.signed(-self.sin * v[0] + self.cos * v[1])]
    }

    /// A canonical vector in world coordinates: `R M v`.
    pub fn vector_out(&self, v: [f64; 2]) -> [f64; 2] {
        let y = self.signed(v[1]);
        [self.cos * v[0] - self.sin * y, self.sin * v[0] + self.cos * y]
    }

    /// A world point in canonical coordinates: `R^T (p - origin)`.
    pub fn point_in(&self, p: [f64; 2]) -> [f64; 2] {
        self.vector_in([p[0] - self.origin[0], p[1] - self.origin[1]])
    }

    /// A canonical point in world coordinates: `R p + origin`.
    pub fn point_out(&self, p: [f64; 2]) -> [f64; 2] {
        let v = self.vector_out(p);
        [v[0] + self.origin[0], v[1] + self.origin[1]]
    }

    /// Applies `vector_in` (`to_frame`) or `vector_out` to `x[i], x[j]` in place.
    pub fn rotate_pair(&self, x: &mut [f64], i: usize, j: usize, to_frame: bool) {
        let v = [x[i], x[j]];
        let r = if to_frame { self.vector_in(v) } else { self.vector_out(v) };
        x[i] = r[0];
        x[j] = r[1];
    }

    /// Applies `point_in` (`to_frame`) or `point_out` to `x[i], x[j]` in place.
    pub fn move_point(&self, x: &mut [f64], i: usize, j: usize, to_frame: bool) {
        let p = [x[i], x[j]];
        let r = if to_frame { self.point_in(p) } else { self.point_out(p) };
        x[i] = r[0];
        x[j] = r[1];
    }

    /// Reorders `count` consecutive items of `width` numbers starting at `x[start]`:
    /// to the canonical order (`to_frame`) or back.
    ///
    /// # Panics
    /// If `count * width` exceeds `4 * MAX_ORDERED`.
    pub fn reorder(&self, x: &mut [f64], start: usize, count: usize, width: usize, to_frame: bool) {
        let n = count * width;
        let mut scratch = [0.0; 4 * MAX_ORDERED];
        scratch[..n].copy_from_slice(&x[start..start + n]);
        for k in 0..count {
            let i = self.item(k);
            let (dst, src) = if to_frame { (k, i) } else { (i, k) };
            x[start + dst * width..start + (dst + 1) * width].copy_from_slice(&scratch[src * width..(src + 1) * width]);
        }
    }

    /// A heading in the frame, `M (a - angle)` (`to_frame`), or back, `M a + angle`.
    pub fn angle_of(&self, a: f64, to_frame: bool) -> f64 {
        if to_frame { self.signed(a - self.angle) } else { self.signed(a) + self.angle }
    }
}

/// A primal-dual point `(w, lambda, nu)` to move between frames.
pub struct PointMut<'a> {
    /// Primal point.
    pub w: &'a mut [f64],
    /// Constraint multipliers.
    pub lambda: &'a mut [f64],
    /// Bound multipliers.
    pub nu: &'a mut [f64],
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn points_and_vectors_round_trip() {
        let f = Frame::new(0.7, [1.5, -2.0]);
        let p = [0.3, 4.0];
        let q = f.point_out(f.point_in(p));
        assert!((q[0] - p[0]).abs() < 1e-12 && (q[1] - p[1]).abs() < 1e-12);
        // The origin maps to zero and the frame's x axis to (1, 0).
        let o = f.point_in([1.5, -2.0]);
        assert!(o[0].abs() < 1e-12 && o[1].abs() < 1e-12);
        let x = f.vector_in([0.7f64.cos(), 0.7f64.sin()]);
        assert!((x[0] - 1.0).abs() < 1e-12 && x[1].abs() < 1e-12);
    }

    #[test]
    fn a_mirrored_frame_reflects_and_round_trips() {
        let f = Frame::new(0.3, [1.0, 2.0]).mirrored();
        let v = [0.4, -1.2];
        let back = f.vector_out(f.vector_in(v));
        assert!((back[0] - v[0]).abs() < 1e-12 && (back[1] - v[1]).abs() < 1e-12);
        // The frame's +y axis in the world is reflected to -y.
        let y = f.vector_in([-(0.3f64).sin(), 0.3f64.cos()]);
        assert!(y[0].abs() < 1e-12 && (y[1] + 1.0).abs() < 1e-12);
        assert!((f.angle_of(f.angle_of(2.0, true), false) - 2.0).abs() < 1e-12);
        assert!((f.angle_of(0.5, true) + 0.2).abs() < 1e-12);
    }

    #[test]
    fn reorder_round_trips() {
        let f = Frame::IDENTITY.with_order(&[2, 0, 1]);
        let world = vec![9.0, 0.0, 0.1, 1.0, 1.1, 2.0, 2.1];
        let mut x = world.clone();
        f.reorder(&mut x, 1, 3, 2, true);
        assert_eq!(x, vec![9.0, 2.0, 2.1, 0.0, 0.1, 1.0, 1.1]);
        f.reorder(&mut x, 1, 3, 2, false);
        assert_eq!(x, world);
    }
}
