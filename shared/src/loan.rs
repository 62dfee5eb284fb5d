//! Writing payloads in place in shared memory: the one `unsafe` of this crate.
//!
//! iceoryx2 hands out an uninitialized sample; our payloads are 5-14 KB, too large to
//! build on the stack and copy. Instead the sample's memory is zeroed where it lies and
//! then filled field by field through `&mut`.
//!
//! Invariant relied on: every payload type is `bytemuck::Zeroable` (checked by its derive:
//! only integers, floats and arrays of them), so all-zero bytes are a valid value.
#![allow(unsafe_code)]

use bytemuck::Zeroable;
use iceoryx2::port::LoanError;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::prelude::ZeroCopySend;
use iceoryx2::sample_mut::SampleMut;
use iceoryx2::service::Service;

/// Loans a sample from `publisher` and zeroes it in place; fill it, then `send()` it.
pub fn loan_zeroed<S: Service, T: Zeroable + ZeroCopySend + core::fmt::Debug>(
    publisher: &Publisher<S, T, ()>,
) -> Result<SampleMut<S, T, ()>, LoanError> {
    let mut sample = publisher.loan_uninit()?;
    let slot = sample.payload_mut();
    // SAFETY: `slot` is a valid, exclusively borrowed `MaybeUninit<T>`; writing
    // `size_of::<T>()` zero bytes stays inside it.
    unsafe { slot.as_mut_ptr().write_bytes(0, 1) };
    // SAFETY: the payload is now all zero bytes, a valid `T` because `T: Zeroable`.
    Ok(unsafe { sample.assume_init() })
}
