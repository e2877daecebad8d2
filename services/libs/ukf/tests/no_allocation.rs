//! The counting global allocator of `test-support` proves that predict and update do not
//! touch the heap, with a control allocation proving that the counter counts.

use nalgebra::{SMatrix, SVector};
use test_support::CountingAllocator;
use ukf::{Gate, SigmaPoints, Ukf, UkfError};

#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator::new();

#[test]
fn predict_and_update_do_not_allocate() {
    let points = SigmaPoints::<9, 11>::spherical_simplex(0.1).expect("valid");
    let mut f =
        Ukf::new(points, SVector::<f64, 9>::repeat(0.1), SMatrix::identity()).expect("valid");
    let q = SMatrix::<f64, 9, 9>::identity() * 1e-3;
    let r = SMatrix::<f64, 3, 3>::identity() * 1e-2;
    let gate = Gate::<3>::chi_square(0.999).expect("valid");
    let mut predicted = true;
    let allocations = ALLOCATOR.count(|| {
        for k in 0..100 {
            predicted &= f
                .predict(
                    &q,
                    |chi: &mut SMatrix<f64, 9, 11>| -> Result<(), UkfError> {
                        chi.apply(|v| *v = 0.99 * *v + 0.01 * v.sin());
                        Ok(())
                    },
                )
                .is_ok();
            let z = SVector::<f64, 3>::new(0.1, 0.1 * (k as f64).sin(), 0.05);
            let _ = f.update(&z, &r, &gate, |x| {
                SVector::<f64, 3>::new(x[0], x[1].sin(), x[2] * x[3])
            });
            let _ = f.update(&SVector::repeat(f64::NAN), &r, &gate, |x| {
                x.fixed_rows::<3>(0).into_owned()
            });
        }
    });
    // Control: one box made while armed is seen, so the zero below is a measurement.
    let control = ALLOCATOR.count(|| drop(std::hint::black_box(Box::new(42u64))));
    assert_eq!(control, 1, "the counting allocator is not counting");
    assert_eq!(
        allocations, 0,
        "heap allocations in 100 predict + 200 update calls"
    );
    // The counted work ran every path: 100 predictions, 100 finite updates (accepted or
    // gated), 100 NaN measurements rejected.
    let stats = f.stats();
    assert!(predicted);
    assert_eq!(stats.predictions, 100);
    assert_eq!(stats.accepted + stats.rejected_gate, 100);
    assert_eq!(stats.rejected_non_finite, 100);
}
