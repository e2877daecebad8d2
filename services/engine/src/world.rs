//! The world stage of the engine: `sim`'s world (truth dynamics and every sensor) and the
//! acquisition step, exactly as the bus runs them: each sensor sample becomes the raw reading
//! the `aods-sim` process publishes (`SensorSample::raw_reading`), and one
//! [`Acquisition::assemble`] per step turns them into the sensor frame and the GPS fix the
//! flight stages receive.

use acquisition::{Acquisition, Cycle};
use astro::time::Epoch;
use ipc_types::RawReading;
use sim::Scenario;
use sim::world::{TruthSnapshot, World};

use crate::EngineError;

/// What the world gives the flight pipeline at one step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WorldSample {
    /// Truth and environment at the step time, for evaluation only.
    pub truth: TruthSnapshot,
    /// What acquisition made of the step's readings: the sensor frame (the prefilter's
    /// input) and the GPS fix (the orbit stage's).
    pub cycle: Cycle,
}

/// `sim`'s world plus acquisition.
#[derive(Debug)]
pub struct WorldStage {
    world: World,
    acquisition: Acquisition,
    readings: Vec<RawReading>,
}

impl WorldStage {
    /// The world of `scenario` (its `seed` seeds every sensor stream).
    ///
    /// # Errors
    /// [`EngineError::Sim`] or [`EngineError::Acquisition`] naming what was refused.
    pub fn new(scenario: &Scenario) -> Result<Self, EngineError> {
        Ok(Self {
            world: World::new(scenario)?,
            acquisition: Acquisition::new(mission::range_limits(scenario))?,
            readings: Vec::with_capacity(sim::world::MAX_SAMPLES_PER_STEP),
        })
    }

    /// Commands the GPS receiver's power rail, effective at the world's current time.
    pub fn set_gps_power(&mut self, on: bool) {
        self.world.set_gps_power(on);
    }

    /// Moves the world to `t` and returns the samples that fell due since the last step,
    /// through acquisition, with the truth at `t`.
    ///
    /// # Errors
    /// [`EngineError::Sim`] if the truth or a model fails.
    pub fn step(&mut self, t: Epoch) -> Result<WorldSample, EngineError> {
        let samples = self.world.step(t)?;
        self.readings.clear();
        self.readings
            .extend(samples.iter().map(sim::SensorSample::raw_reading));
        let cycle = self.acquisition.assemble(&self.readings);
        let truth = self.world.truth_snapshot()?;
        Ok(WorldSample { truth, cycle })
    }
}
