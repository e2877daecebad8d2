//! Dev-only helpers shared by the AODS test suites and benches (never a normal dependency):
//!
//! - [`CountingAllocator`]: a global allocator that counts the heap allocations of a closure on
//!   the calling thread, for the "no allocation per step" tests of the pure libraries;
//! - `attitude` (feature `attitude`): the closed-loop truth of the attitude-filter tests and
//!   bench (rigid body, circular orbit, dipole field, noisy sensors);
//! - `orbit` (feature `orbit`): the truth trajectory, GPS receiver and filter set-up of the
//!   orbit-filter tests.
//!
//! # Examples
//!
//! ```
//! use test_support::CountingAllocator;
//!
//! #[global_allocator]
//! static ALLOCATOR: CountingAllocator = CountingAllocator::new();
//!
//! let mut sum = 0.0;
//! assert_eq!(ALLOCATOR.count(|| sum = [1.0, 2.0].iter().sum()), 0);
//! assert_eq!(ALLOCATOR.count(|| drop(std::hint::black_box(vec![sum; 4]))), 1);
//! ```

mod alloc;
#[cfg(feature = "attitude")]
pub mod attitude;
#[cfg(feature = "orbit")]
pub mod orbit;

pub use alloc::CountingAllocator;
