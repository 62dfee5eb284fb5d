//! The number type the problem definitions are generic over.

use num_dual::DualNum;

/// A real number or a `num-dual` dual number over `f64`.
///
/// Problem functions are written once against this trait; evaluating them with `f64`
/// gives values, with [`num_dual::Dual64`] directional first derivatives and with
/// [`num_dual::HyperDual64`] second derivatives, all exact to rounding.
pub trait Scalar: DualNum<Primitive = f64> + Copy {}

impl<T: DualNum<Primitive = f64> + Copy> Scalar for T {}
