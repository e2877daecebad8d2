//! One acquisition cycle through the prefilter: the call both the prefilter service and the
//! in-process engine make, so the two give bit-identical results.

use nalgebra::UnitQuaternion;

use crate::{MagVector, Prefilter, PrefilterError, SunVector};

/// Number of star trackers (one on the frame, one on the boom).
pub const STAR_TRACKER_COUNT: usize = 2;

/// The attitude-sensor samples of one acquisition cycle, as plain arrays (the bus payload's
/// fields); `None` where a sensor produced nothing new.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AttitudeSamples<const N: usize> {
    /// Sun-sensor photocurrents, A.
    pub sun_currents_a: Option<[f64; N]>,
    /// Magnetometer reading, body axes, nT.
    pub mag_body_nt: Option<[f64; 3]>,
    /// Star-tracker solutions `q_body_from_eci`, scalar first `[w, x, y, z]`; index 0 = frame,
    /// 1 = boom.
    pub star_tracker_q_wxyz: [Option<[f64; 4]>; STAR_TRACKER_COUNT],
}

/// What the prefilter made of one cycle: `None` where nothing arrived, otherwise the accepted
/// vector or the reason it was withheld.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PrefilteredSamples {
    /// Max Current sun vector.
    pub sun: Option<Result<SunVector, PrefilterError>>,
    /// Magnetometer vector.
    pub mag: Option<Result<MagVector, PrefilterError>>,
    /// Star-tracker quaternions, same indices as the input.
    pub star_trackers: [Option<Result<UnitQuaternion<f64>, PrefilterError>>; STAR_TRACKER_COUNT],
}

impl<const N: usize> Prefilter<N> {
    /// Runs every fresh sample of one cycle through its check ([`Prefilter::sun_vector`],
    /// [`Prefilter::magnetometer`], [`Prefilter::star_tracker`]), counting rejections.
    pub fn process(&mut self, samples: &AttitudeSamples<N>) -> PrefilteredSamples {
        PrefilteredSamples {
            sun: samples.sun_currents_a.as_ref().map(|c| self.sun_vector(c)),
            mag: samples.mag_body_nt.as_ref().map(|b| self.magnetometer(b)),
            star_trackers: samples
                .star_tracker_q_wxyz
                .map(|q| q.map(|q| self.star_tracker(&q))),
        }
    }
}
