//! What the attitude filter did with one step's measurements, in the form both the bus
//! service (`aods-attitude-ukf`, into `ipc_types::AttitudeEstimate`) and the in-process engine
//! report it, so the two cannot drift apart.

use attitude_ukf::{AttitudeError, StepReport, UpdateOutcome};

/// The outcome of one attitude measurement update.
pub type AttitudeOutcome = Result<UpdateOutcome, AttitudeError>;

/// Accepted updates of one step, in the bit order of
/// `ipc_types::AttitudeEstimate::measurements_used`: sun, magnetometer, frame star tracker
/// (index 0), boom star tracker (index 1). A sun and magnetometer pair applied as one QUEST
/// attitude (the coarse attitude update, [`StepReport::vector_pair`]) sets both vector bits and
/// carries its one 3-dof NIS in both slots.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AcceptedUpdates {
    /// Bit `i` set when measurement `i` was accepted.
    pub measurements_used: u8,
    /// Normalised innovation squared of each accepted update (3 dof each); 0 where its bit
    /// is clear.
    pub nis: [f64; 4],
}

impl AcceptedUpdates {
    /// The summary of a filter step's `report` and the boom tracker's separate update.
    pub fn of(report: &StepReport, boom: Option<&AttitudeOutcome>) -> AcceptedUpdates {
        let outcomes = [
            report.sun.as_ref(),
            report.magnetometer.as_ref(),
            report.star_tracker.as_ref(),
            boom,
        ];
        let mut summary = AcceptedUpdates::default();
        for (i, outcome) in outcomes.into_iter().enumerate() {
            if let Some(Ok(UpdateOutcome::Accepted { nis })) = outcome {
                summary.measurements_used |= 1 << i;
                summary.nis[i] = *nis;
            }
        }
        if let Some(Ok(UpdateOutcome::Accepted { nis })) = report.vector_pair {
            summary.measurements_used |= 0b11;
            summary.nis[0] = nis;
            summary.nis[1] = nis;
        }
        summary
    }

    /// NIS of measurement `i` if it was accepted, else NaN (a missing sample for the
    /// statistics, never a zero).
    pub fn nis_or_nan(&self, i: usize) -> f64 {
        if self.measurements_used & (1 << i) != 0 {
            self.nis[i]
        } else {
            f64::NAN
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn accepted_updates_set_their_bit_and_nis_only() {
        let report = StepReport {
            sun: Some(Ok(UpdateOutcome::Accepted { nis: 2.5 })),
            magnetometer: Some(Err(AttitudeError::NonFinite("magnetometer"))),
            star_tracker: None,
            ..StepReport::default()
        };
        let boom = Ok(UpdateOutcome::Accepted { nis: 4.0 });
        let summary = AcceptedUpdates::of(&report, Some(&boom));
        assert_eq!(summary.measurements_used, 0b1001);
        assert_eq!(summary.nis, [2.5, 0.0, 0.0, 4.0]);
        assert_eq!(summary.nis_or_nan(0), 2.5);
        assert!(summary.nis_or_nan(1).is_nan());
    }

    #[test]
    fn a_joint_vector_pair_update_sets_both_vector_bits() {
        let report = StepReport {
            vector_pair: Some(Ok(UpdateOutcome::Accepted { nis: 1.5 })),
            ..StepReport::default()
        };
        let summary = AcceptedUpdates::of(&report, None);
        assert_eq!(summary.measurements_used, 0b0011);
        assert_eq!(summary.nis, [1.5, 1.5, 0.0, 0.0]);
    }
}
