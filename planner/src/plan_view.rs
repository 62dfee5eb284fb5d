//! How a problem's trajectories are drawn: the plane its figures show and the regions
//! an instance keeps out of ([`Ocp::plan_view`](crate::Ocp::plan_view)), so that the
//! lab draws any problem's trajectories without knowing it.

/// A plane of a problem's states, and an instance's keep-out regions in it.
#[derive(Debug, Clone)]
pub struct PlanView {
    /// Horizontal axis, with its unit (`"x (m)"`).
    pub x_label: &'static str,
    /// Vertical axis, with its unit.
    pub y_label: &'static str,
    /// Whether both axes share one scale (positions in a plane: a circle stays round).
    pub equal_axes: bool,
    /// The point of one node's states `z` in the plane.
    pub point: fn(&[f64]) -> [f64; 2],
    /// The regions the instance keeps out of (obstacles), drawn filled.
    pub regions: Vec<Region>,
}

/// An axis-aligned ellipse of the plane (a circle where both semi-axes agree).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Region {
    /// Centre.
    pub center: [f64; 2],
    /// Semi-axes along x and y.
    pub semi_axes: [f64; 2],
}
