//! A counting global allocator proves that predict and update do not touch the heap.
#![allow(unsafe_code)] // the GlobalAlloc impl below; it only forwards to the system allocator

use nalgebra::{SMatrix, SVector};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};
use ukf::{Gate, SigmaPoints, Ukf, UkfError};

struct Counting;
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards every call unchanged to `System`, only counting allocations.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn predict_and_update_do_not_allocate() {
    let points = SigmaPoints::<9, 11>::spherical_simplex(0.1).expect("valid");
    let mut f =
        Ukf::new(points, SVector::<f64, 9>::repeat(0.1), SMatrix::identity()).expect("valid");
    let q = SMatrix::<f64, 9, 9>::identity() * 1e-3;
    let r = SMatrix::<f64, 3, 3>::identity() * 1e-2;
    let gate = Gate::<3>::chi_square(0.999).expect("valid");
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    for k in 0..100 {
        f.predict(
            &q,
            |chi: &mut SMatrix<f64, 9, 11>| -> Result<(), UkfError> {
                chi.apply(|v| *v = 0.99 * *v + 0.01 * v.sin());
                Ok(())
            },
        )
        .expect("predict");
        let z = SVector::<f64, 3>::new(0.1, 0.1 * (k as f64).sin(), 0.05);
        let _ = f.update(&z, &r, &gate, |x| {
            SVector::<f64, 3>::new(x[0], x[1].sin(), x[2] * x[3])
        });
        let _ = f.update(&SVector::repeat(f64::NAN), &r, &gate, |x| {
            x.fixed_rows::<3>(0).into_owned()
        });
    }
    let allocations = ALLOCATIONS.load(Ordering::Relaxed) - before;
    assert_eq!(
        allocations, 0,
        "heap allocations in 100 predict + 200 update calls"
    );
    assert_eq!(f.stats().predictions, 100);
}
