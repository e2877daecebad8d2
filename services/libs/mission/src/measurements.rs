//! The prefilter stage: one acquisition frame in, the bus's measurement payloads out. The
//! `aods-prefilter` process calls [`PrefilterStage::step`] for every frame it accepts and
//! publishes what it returns; the in-process engine calls it for the frame of each step and
//! hands the same payloads to the attitude stage.

use ipc_types::{MagVector, STAR_TRACKER_COUNT, SensorFrame, StarTrackerQuat, SunVector};
use prefilter::{Prefilter, PrefilterCounters, PrefilteredSamples};

use crate::config::prefilter_config;
use crate::error::MissionError;
use crate::scenario::{SUN_SENSOR_COUNT, Scenario};
use crate::wire;

/// What the stage made of one frame: the payloads to publish, and the prefilter's own result
/// (with the reason of every withheld sample, for the log).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PrefilterOutputs {
    /// The sun vector, marked invalid when the prefilter withheld the Sun; `None` when the
    /// frame had no sun-sensor reading.
    pub sun: Option<SunVector>,
    /// The magnetometer vector, when the frame had an acceptable reading.
    pub mag: Option<MagVector>,
    /// Each star tracker's accepted quaternion (index 0 frame, 1 boom).
    pub star_trackers: [Option<StarTrackerQuat>; STAR_TRACKER_COUNT],
    /// The prefilter's result, reasons included.
    pub result: PrefilteredSamples,
}

/// The prefilter ([`Prefilter`], Max Current and the vector checks) configured from the
/// scenario by [`prefilter_config`].
#[derive(Clone, Debug)]
pub struct PrefilterStage {
    prefilter: Prefilter<SUN_SENSOR_COUNT>,
}

impl PrefilterStage {
    /// The stage of `scenario`.
    ///
    /// # Errors
    /// [`MissionError::Prefilter`] if the prefilter refuses the scenario's sensor figures.
    pub fn new(scenario: &Scenario) -> Result<Self, MissionError> {
        Ok(Self {
            prefilter: Prefilter::new(prefilter_config(scenario))?,
        })
    }

    /// Rejection and acceptance counts since start.
    pub fn counters(&self) -> &PrefilterCounters {
        self.prefilter.counters()
    }

    /// Runs one frame through the prefilter.
    pub fn step(&mut self, frame: &SensorFrame) -> PrefilterOutputs {
        let result = self.prefilter.process(&wire::attitude_samples(frame));
        let mut star_trackers = [None; STAR_TRACKER_COUNT];
        for (index, (slot, q)) in star_trackers
            .iter_mut()
            .zip(&result.star_trackers)
            .enumerate()
        {
            if let Some(Ok(q)) = q {
                // STAR_TRACKER_COUNT (2) fits in a u8.
                *slot = Some(wire::star_tracker_quat(index as u8, q));
            }
        }
        PrefilterOutputs {
            sun: result.sun.as_ref().map(wire::sun_vector),
            mag: result
                .mag
                .as_ref()
                .and_then(|m| m.as_ref().ok())
                .map(wire::mag_vector),
            star_trackers,
            result,
        }
    }
}
