//! Where each state and control sits in the stacked primal vector.

/// Dimensions of a discretized OCP and the stacking of `SPEC.md` section 1:
/// `w = (z_0, u_0, z_1, u_1, ..., u_{N-2}, z_{N-1})`.
///
/// Stage `t` (states `z_t`, control `u_t`, next states `z_{t+1}`) is the contiguous
/// window `w[offset(t) .. offset(t) + 2 nx + nu]`, which is what lets every stage
/// function be differentiated on its own few variables.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Layout {
    /// States per node.
    pub nx: usize,
    /// Controls per interval.
    pub nu: usize,
    /// Number of nodes `N` (there are `N - 1` control intervals).
    pub nodes: usize,
}

impl Layout {
    /// Length of `w`: `N nx + (N - 1) nu`.
    pub fn n_w(&self) -> usize {
        self.nodes * self.nx + (self.nodes - 1) * self.nu
    }

    /// Number of control intervals `N - 1`.
    pub fn intervals(&self) -> usize {
        self.nodes - 1
    }

    /// Offset of `z_t` in `w`.
    pub fn state(&self, t: usize) -> usize {
        t * (self.nx + self.nu)
    }

    /// Offset of `u_t` in `w` (`t < N - 1`).
    pub fn control(&self, t: usize) -> usize {
        self.state(t) + self.nx
    }

    /// The window of stage `t`: `(z_t, u_t, z_{t+1})`, or only `z_{N-1}` at the last node.
    pub fn window(&self, t: usize) -> std::ops::Range<usize> {
        let start = self.state(t);
        let len = if t + 1 < self.nodes { 2 * self.nx + self.nu } else { self.nx };
        start..start + len
    }

    /// The states `z_t` as a range of `w`.
    pub fn states(&self, t: usize) -> std::ops::Range<usize> {
        self.state(t)..self.state(t) + self.nx
    }

    /// The controls `u_t` as a range of `w`.
    pub fn controls(&self, t: usize) -> std::ops::Range<usize> {
        self.control(t)..self.control(t) + self.nu
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rover_and_pdg_sizes() {
        let rover = Layout { nx: 6, nu: 2, nodes: 61 };
        assert_eq!(rover.n_w(), 486);
        assert_eq!(rover.window(59), 472..486);
        assert_eq!(rover.window(60), 480..486);
        let pdg = Layout { nx: 7, nu: 3, nodes: 21 };
        assert_eq!(pdg.n_w(), 207);
        assert_eq!(pdg.controls(19), 197..200);
        assert_eq!(pdg.states(20), 200..207);
    }
}
