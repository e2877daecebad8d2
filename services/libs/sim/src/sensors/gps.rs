//! GPS receiver (NovAtel OEM615-like): ECEF navigation fixes at whole multiples of the fix
//! period in GPS time while powered and locked; silent while off and during the
//! time-to-first-fix after each power-on (docs/reference.md sec. 5: TTFF about 35-50 s).
//!
//! Error per ECEF axis = white N(0, sigma_w^2) + first-order Gauss-Markov (stationary sigma,
//! correlation time tau; [`crate::rng::GaussMarkov`]), for position and velocity separately.
//! The Gauss-Markov state is redrawn from its stationary distribution at each lock, and
//! propagated exactly between fixes. Fixes carry their GPS time tag (the receiver's clock is
//! steered to GPS time, so the tag is the true time of validity).

use astro::time::Epoch;
use nalgebra::Vector3;

use crate::rng::{GaussMarkov, NoiseStream, StreamId};
use crate::scenario::GpsConfig;
use crate::schedule::PeriodicSchedule;

/// One navigation fix, as the receiver reports it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GpsFrame {
    /// Time the fix is valid for.
    pub t: Epoch,
    /// Receiver time tag: GPS seconds since 1980-01-06T00:00:00 GPS.
    pub gps_time_s: f64,
    /// Position, ECEF (ITRF) (m).
    pub r_ecef_m: [f64; 3],
    /// Velocity relative to the rotating Earth, ECEF (ITRF) (m/s).
    pub v_ecef_m_s: [f64; 3],
}

/// Receiver power and tracking state.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GpsState {
    /// Rail off: no output.
    Off,
    /// Powered, searching: the first fix comes at `first_fix`.
    Acquiring {
        /// Time of the first fix of this power-on.
        first_fix: Epoch,
    },
    /// Powered and locked: fixes every period.
    Locked,
}

/// The GPS receiver model.
#[derive(Clone, Debug)]
pub struct GpsReceiver {
    cfg: GpsConfig,
    noise: NoiseStream,
    position_gm: [GaussMarkov; 3],
    velocity_gm: [GaussMarkov; 3],
    state: GpsState,
    fixes: Option<PeriodicSchedule>,
    last_fix: Option<Epoch>,
    powered_s: f64,
    powered_since: Option<Epoch>,
}

impl GpsReceiver {
    /// From a validated configuration and the scenario seed; powered at `start` if the
    /// configuration says so.
    pub fn new(cfg: &GpsConfig, seed: u64, start: Epoch) -> Self {
        let mut rx = Self {
            cfg: cfg.clone(),
            noise: NoiseStream::new(seed, StreamId::Gps),
            position_gm: [GaussMarkov::new(cfg.position_gm_sigma_m, cfg.gm_tau_s); 3],
            velocity_gm: [GaussMarkov::new(cfg.velocity_gm_sigma_m_s, cfg.gm_tau_s); 3],
            state: GpsState::Off,
            fixes: None,
            last_fix: None,
            powered_s: 0.0,
            powered_since: None,
        };
        if cfg.initially_powered {
            rx.set_power(start, true);
        }
        rx
    }

    /// The power command, effective at `t`. Powering an already powered receiver, or
    /// unpowering an unpowered one, changes nothing. A receiver with `enabled = false` never
    /// draws power nor produces fixes.
    pub fn set_power(&mut self, t: Epoch, on: bool) {
        match (on, self.state) {
            (true, GpsState::Off) if self.cfg.enabled => {
                let ttff = self.noise.uniform(self.cfg.ttff_min_s, self.cfg.ttff_max_s);
                let first_fix = self.grid_time_at_or_after(t.plus_seconds(ttff));
                self.state = GpsState::Acquiring { first_fix };
                self.fixes = Some(PeriodicSchedule::new(first_fix, self.cfg.period_s));
                self.powered_since = Some(t);
            }
            (false, GpsState::Acquiring { .. } | GpsState::Locked) => {
                self.state = GpsState::Off;
                self.fixes = None;
                if let Some(since) = self.powered_since.take() {
                    self.powered_s += t.seconds_since(since);
                }
            }
            _ => {}
        }
    }

    /// Power and tracking state.
    pub fn state(&self) -> GpsState {
        self.state
    }

    /// Whether the rail is on.
    pub fn is_powered(&self) -> bool {
        self.state != GpsState::Off
    }

    /// Total powered time up to `t` (s), for the duty cycle and energy budget.
    pub fn powered_seconds(&self, t: Epoch) -> f64 {
        self.powered_s
            + self
                .powered_since
                .map_or(0.0, |since| t.seconds_since(since))
    }

    /// When the next fix is due, if any.
    pub fn next_fix_time(&self) -> Option<Epoch> {
        self.fixes.map(|f| f.next())
    }

    /// How many fixes fall due at or before `t` (if the power stays as it is).
    pub fn fixes_due_by(&self, t: Epoch) -> u64 {
        self.fixes.map_or(0, |f| f.count_due_by(t))
    }

    /// Produces the fix due at [`Self::next_fix_time`] from the true ECEF state at that time,
    /// and schedules the next one; `None` (and no noise drawn) if no fix is due.
    pub fn fix(&mut self, r_ecef_m: &Vector3<f64>, v_ecef_m_s: &Vector3<f64>) -> Option<GpsFrame> {
        let t = self.next_fix_time()?;
        match (self.state, self.last_fix) {
            (GpsState::Locked, Some(last)) => {
                let dt = t.seconds_since(last);
                for gm in self
                    .position_gm
                    .iter_mut()
                    .chain(self.velocity_gm.iter_mut())
                {
                    gm.advance(dt, &mut self.noise);
                }
            }
            _ => {
                for gm in self
                    .position_gm
                    .iter_mut()
                    .chain(self.velocity_gm.iter_mut())
                {
                    gm.restart(&mut self.noise);
                }
                self.state = GpsState::Locked;
            }
        }
        let mut r = [0.0; 3];
        let mut v = [0.0; 3];
        for i in 0..3 {
            r[i] = r_ecef_m[i]
                + self.position_gm[i].value()
                + self.noise.normal(self.cfg.position_white_sigma_m);
            v[i] = v_ecef_m_s[i]
                + self.velocity_gm[i].value()
                + self.noise.normal(self.cfg.velocity_white_sigma_m_s);
        }
        self.last_fix = Some(t);
        if let Some(f) = self.fixes.as_mut() {
            f.advance();
        }
        Some(GpsFrame {
            t,
            gps_time_s: t.gps_seconds(),
            r_ecef_m: r,
            v_ecef_m_s: v,
        })
    }

    /// The first whole multiple of the fix period in GPS time at or after `t`.
    fn grid_time_at_or_after(&self, t: Epoch) -> Epoch {
        let p = self.cfg.period_s;
        Epoch::from_gps_seconds((t.gps_seconds() / p).ceil() * p)
    }
}
