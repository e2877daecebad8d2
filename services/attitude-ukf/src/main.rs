//! `aods-attitude-ukf`: the bus shell of attitude determination. Per lockstep step: drain the
//! prefiltered vectors and the orbit estimate (one input guard each: duplicates, time
//! backwards, NaN), step the estimate, publish it, report health. Inputs that are missing at a
//! step (a dead prefilter, a stale orbit) leave the estimate propagating without a measurement
//! and flag it stale.
//!
//! STUB: the estimate is the latest star-tracker quaternion (the frame tracker preferred), held
//! between measurements and flagged stale once older than [`STALE_AFTER_S`]; sun and
//! magnetometer vectors are checked and counted but not used. `attitude_ukf::AttitudeUkf`
//! replaces it once the scenario-to-filter configuration mapping and the reference-vector
//! computation are shared with the in-process engine.

use bus::{InputGuard, Publisher, ServiceArgs, StageShell, StepReport, Subscriber};
use ipc_types::{AttitudeEstimate, MagVector, OrbitEstimate, Stage, StarTrackerQuat, SunVector};
use std::process::ExitCode;

/// A star-tracker solution older than this flags the estimate stale, ns (10 s).
const STALE_AFTER_NS: i64 = 10_000_000_000;
/// The same, s, for the documentation.
const STALE_AFTER_S: f64 = STALE_AFTER_NS as f64 * 1e-9;

/// Bit of `AttitudeEstimate::measurements_used` for star tracker `index`.
fn star_tracker_bit(index: u8) -> u8 {
    4 << index.min(1)
}

fn run() -> Result<(), String> {
    let args = ServiceArgs::from_env().map_err(|e| e.to_string())?;
    let shell = StageShell::open(Stage::AttitudeUkf, &args).map_err(|e| e.to_string())?;
    let bus = shell.bus();
    let sun: Subscriber<SunVector> = bus.subscriber().map_err(|e| e.to_string())?;
    let mag: Subscriber<MagVector> = bus.subscriber().map_err(|e| e.to_string())?;
    let star_tracker: Subscriber<StarTrackerQuat> = bus.subscriber().map_err(|e| e.to_string())?;
    let orbit: Subscriber<OrbitEstimate> = bus.subscriber().map_err(|e| e.to_string())?;
    let mut estimate_out: Publisher<AttitudeEstimate> =
        bus.publisher().map_err(|e| e.to_string())?;
    let mut guards: [InputGuard; 4] = Default::default();
    let mut estimate = AttitudeEstimate::default();
    let mut last_update_ns: Option<i64> = None;
    let mut stale_steps = 0u64;
    tracing::info!(
        stale_after_s = STALE_AFTER_S,
        "attitude determination ready (STUB)"
    );

    let exit = shell
        .run_consumer::<bus::BusError>(
            &[Stage::Prefilter, Stage::OrbitUkf],
            &[&sun, &mag, &star_tracker, &orbit],
            |shell, step| {
                let [g_sun, g_mag, g_st, g_orbit] = &mut guards;
                let reject = |what: &str, reason| tracing::warn!(what, ?reason, "input rejected");
                sun.drain(|r| {
                    if let Err(e) = g_sun.check(&r.header, &r.payload) {
                        reject("sun vector", e);
                    }
                })?;
                mag.drain(|r| {
                    if let Err(e) = g_mag.check(&r.header, &r.payload) {
                        reject("magnetometer vector", e);
                    }
                })?;
                orbit.drain(|r| {
                    if let Err(e) = g_orbit.check(&r.header, &r.payload) {
                        reject("orbit estimate", e);
                    }
                })?;
                estimate.measurements_used = 0;
                let mut best: Option<StarTrackerQuat> = None;
                star_tracker.drain(|r| match g_st.check(&r.header, &r.payload) {
                    Ok(()) => {
                        if best.is_none_or(|b| r.payload.tracker_index < b.tracker_index) {
                            best = Some(r.payload);
                        }
                        last_update_ns = Some(r.header.t_valid_ns);
                    }
                    Err(e) => reject("star-tracker quaternion", e),
                })?;
                if let Some(q) = best {
                    estimate.q_body_from_eci_wxyz = q.q_body_from_eci_wxyz;
                    estimate.measurements_used = star_tracker_bit(q.tracker_index);
                }
                let fresh = last_update_ns.is_some_and(|t| step.t_ns - t <= STALE_AFTER_NS);
                estimate.stale = u8::from(!fresh);
                if !fresh {
                    stale_steps += 1;
                }
                if last_update_ns.is_some() {
                    estimate_out.send(step.t_ns, shell.published_ns(step.t_ns), &estimate)?;
                }
                let inputs = guards
                    .iter()
                    .fold(bus::GuardCounts::default(), |acc, g| acc.plus(g.counts()));
                Ok(StepReport {
                    inputs,
                    stale_steps,
                    finished: false,
                })
            },
        )
        .map_err(|e| e.to_string())?;
    tracing::info!(?exit, "attitude determination stopped");
    Ok(())
}

fn main() -> ExitCode {
    bus::init_tracing("aods-attitude-ukf");
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            tracing::error!("aods-attitude-ukf: {e}");
            ExitCode::FAILURE
        }
    }
}
