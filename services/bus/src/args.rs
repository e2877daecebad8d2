//! The command line common to every AODS service process, with environment fallbacks for
//! deployment under systemd (`AODS_DOMAIN`, `AODS_SCENARIO`).

use crate::BusError;
use std::path::PathBuf;
use std::time::Duration;

/// How the services are paced.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Timing {
    /// Deterministic lockstep: the simulator advances only after every consumer marked the
    /// step done. `stage_timeout` is the wall time after which a silent stage is declared
    /// absent (dead or hung) and no longer waited for.
    Lockstep {
        /// Wall-clock time before a lagging stage is declared absent.
        stage_timeout: Duration,
    },
    /// Real time, sped up by `speed` (1 = wall clock); nobody waits for anybody.
    Realtime {
        /// Simulated seconds per wall-clock second, > 0.
        speed: f64,
    },
}

/// Where sensor acquisition reads its devices (`--devices`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Devices {
    /// The device emulator's raw topics (`aods-sim`; hardware in the loop over shared memory).
    #[default]
    Emulated,
    /// Real Linux interfaces: serial lines, IIO, GPIO (paths from the scenario).
    Linux,
}

impl Devices {
    /// The name `--devices` takes.
    pub fn name(self) -> &'static str {
        match self {
            Devices::Emulated => "emulated",
            Devices::Linux => "linux",
        }
    }
}

/// Default wall time before a lagging lockstep stage is declared absent. Generous compared with
/// one step's processing (milliseconds), so a loaded machine does not break determinism.
pub const DEFAULT_STAGE_TIMEOUT: Duration = Duration::from_secs(2);

/// The parsed common command line of a service process.
#[derive(Debug, Clone, PartialEq)]
pub struct ServiceArgs {
    /// Name of the iceoryx2 domain (`--domain` or `AODS_DOMAIN`, default `default`).
    pub domain: String,
    /// Pacing (`--realtime [--speed X]`, `--stage-timeout-ms N`; lockstep by default).
    pub timing: Timing,
    /// Scenario file (`--scenario FILE` or `AODS_SCENARIO`); `None` = the built-in default.
    pub scenario: Option<PathBuf>,
    /// Seed override (`--seed S`).
    pub seed: Option<u64>,
    /// Duration override, s (`--duration-s X`).
    pub duration_s: Option<f64>,
    /// Replay file for the acquisition's replay backend (`--replay FILE`).
    pub replay: Option<PathBuf>,
    /// A bus recording the simulator replays instead of simulating its world
    /// (`--recording FILE`; `aods replay`).
    pub recording: Option<PathBuf>,
    /// Record every sample this service publishes into this MCAP file (`--record FILE`;
    /// [`crate::StageShell::record`]).
    pub record: Option<PathBuf>,
    /// The supervisor's pid (`--supervisor-pid PID`): the service leaves its run loop when
    /// that process is no longer its parent ([`crate::supervision`]).
    pub supervisor_pid: Option<u32>,
    /// Ask for memory locking and `SCHED_FIFO` at the end of start-up (`--rt`;
    /// [`crate::realtime`]).
    pub rt: bool,
    /// Directory of the filters' checkpoint store (`--state-dir DIR`; default:
    /// [`crate::checkpoint::store_dir`]).
    pub state_dir: Option<PathBuf>,
    /// Acquisition's device backend (`--devices emulated|linux`; `--replay FILE` overrides).
    pub devices: Devices,
    /// The `CLOCK_MONOTONIC` instant, ns, at which the scenario's epoch is
    /// (`--time-anchor-ns N`): the OBC clock as set by ground before the run, shared by
    /// acquisition's cycles and the device emulator's world on one machine (`aods run` gives
    /// it in real time; docs/design.md "Flight timing"). Without it acquisition reads the
    /// system clock and anchors its cycles at its own start.
    pub time_anchor_ns: Option<i64>,
}

impl ServiceArgs {
    /// Parses `std::env::args()` (the program name skipped) with the environment fallbacks.
    pub fn from_env() -> Result<ServiceArgs, BusError> {
        let args: Vec<String> = std::env::args().skip(1).collect();
        let env = |name: &str| std::env::var(name).ok().filter(|v| !v.is_empty());
        Self::parse(&args, env("AODS_DOMAIN"), env("AODS_SCENARIO"))
    }

    /// Parses `args` (without the program name); `env_domain` and `env_scenario` are the
    /// fallbacks used when the flag is absent.
    pub fn parse(
        args: &[String],
        env_domain: Option<String>,
        env_scenario: Option<String>,
    ) -> Result<ServiceArgs, BusError> {
        let mut parsed = ServiceArgs {
            domain: env_domain.unwrap_or_else(|| "default".to_string()),
            timing: Timing::Lockstep {
                stage_timeout: DEFAULT_STAGE_TIMEOUT,
            },
            scenario: env_scenario.map(PathBuf::from),
            seed: None,
            duration_s: None,
            replay: None,
            recording: None,
            record: None,
            supervisor_pid: None,
            rt: false,
            state_dir: None,
            devices: Devices::default(),
            time_anchor_ns: None,
        };
        let mut realtime = false;
        let mut speed: f64 = 1.0;
        let mut stage_timeout = DEFAULT_STAGE_TIMEOUT;
        let mut it = args.iter();
        while let Some(flag) = it.next() {
            let mut value = || {
                it.next().cloned().ok_or_else(|| BusError::InvalidArgument {
                    argument: flag.clone(),
                    reason: "needs a value".to_string(),
                })
            };
            match flag.as_str() {
                "--domain" => parsed.domain = value()?,
                "--realtime" => realtime = true,
                "--speed" => speed = number(flag, &value()?)?,
                "--stage-timeout-ms" => {
                    stage_timeout = Duration::from_millis(number(flag, &value()?)?);
                }
                "--scenario" => parsed.scenario = Some(PathBuf::from(value()?)),
                "--seed" => parsed.seed = Some(number(flag, &value()?)?),
                "--duration-s" => parsed.duration_s = Some(number(flag, &value()?)?),
                "--replay" => parsed.replay = Some(PathBuf::from(value()?)),
                "--recording" => parsed.recording = Some(PathBuf::from(value()?)),
                "--record" => parsed.record = Some(PathBuf::from(value()?)),
                "--supervisor-pid" => parsed.supervisor_pid = Some(number(flag, &value()?)?),
                "--rt" => parsed.rt = true,
                "--state-dir" => parsed.state_dir = Some(PathBuf::from(value()?)),
                "--devices" => {
                    parsed.devices = match value()?.as_str() {
                        "emulated" => Devices::Emulated,
                        "linux" => Devices::Linux,
                        other => {
                            return Err(BusError::InvalidArgument {
                                argument: flag.clone(),
                                reason: format!("{other:?} is not emulated or linux"),
                            });
                        }
                    }
                }
                "--time-anchor-ns" => parsed.time_anchor_ns = Some(number(flag, &value()?)?),
                other => {
                    return Err(BusError::InvalidArgument {
                        argument: other.to_string(),
                        reason: "unknown flag".to_string(),
                    });
                }
            }
        }
        if !(speed.is_finite() && speed > 0.0) {
            return Err(BusError::InvalidArgument {
                argument: "--speed".to_string(),
                reason: format!("must be a positive number, got {speed}"),
            });
        }
        if parsed
            .duration_s
            .is_some_and(|d| !(d.is_finite() && d > 0.0))
        {
            return Err(BusError::InvalidArgument {
                argument: "--duration-s".to_string(),
                reason: "must be a positive number of seconds".to_string(),
            });
        }
        parsed.timing = if realtime {
            Timing::Realtime { speed }
        } else {
            Timing::Lockstep { stage_timeout }
        };
        Ok(parsed)
    }

    /// The arguments that reproduce this command line (for spawning children).
    pub fn to_args(&self) -> Vec<String> {
        let mut out = vec!["--domain".to_string(), self.domain.clone()];
        match self.timing {
            Timing::Lockstep { stage_timeout } => {
                out.push("--stage-timeout-ms".to_string());
                out.push(stage_timeout.as_millis().to_string());
            }
            Timing::Realtime { speed } => {
                out.push("--realtime".to_string());
                out.push("--speed".to_string());
                out.push(speed.to_string());
            }
        }
        if let Some(s) = &self.scenario {
            out.push("--scenario".to_string());
            out.push(s.display().to_string());
        }
        if let Some(seed) = self.seed {
            out.push("--seed".to_string());
            out.push(seed.to_string());
        }
        if let Some(d) = self.duration_s {
            out.push("--duration-s".to_string());
            out.push(d.to_string());
        }
        if let Some(r) = &self.replay {
            out.push("--replay".to_string());
            out.push(r.display().to_string());
        }
        if let Some(r) = &self.recording {
            out.push("--recording".to_string());
            out.push(r.display().to_string());
        }
        if let Some(r) = &self.record {
            out.push("--record".to_string());
            out.push(r.display().to_string());
        }
        if let Some(pid) = self.supervisor_pid {
            out.push("--supervisor-pid".to_string());
            out.push(pid.to_string());
        }
        if self.rt {
            out.push("--rt".to_string());
        }
        if let Some(dir) = &self.state_dir {
            out.push("--state-dir".to_string());
            out.push(dir.display().to_string());
        }
        if self.devices != Devices::default() {
            out.push("--devices".to_string());
            out.push(self.devices.name().to_string());
        }
        if let Some(anchor) = self.time_anchor_ns {
            out.push("--time-anchor-ns".to_string());
            out.push(anchor.to_string());
        }
        out
    }
}

fn number<T: std::str::FromStr>(flag: &str, text: &str) -> Result<T, BusError> {
    text.parse().map_err(|_| BusError::InvalidArgument {
        argument: flag.to_string(),
        reason: format!("not a valid number: {text:?}"),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn strings(args: &[&str]) -> Vec<String> {
        args.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn defaults_are_lockstep_in_the_default_domain() {
        let a = ServiceArgs::parse(&[], None, None).expect("empty command line is valid");
        assert_eq!(a.domain, "default");
        assert_eq!(
            a.timing,
            Timing::Lockstep {
                stage_timeout: DEFAULT_STAGE_TIMEOUT
            }
        );
    }

    #[test]
    fn flags_override_the_environment_and_round_trip() {
        let a = ServiceArgs::parse(
            &strings(&[
                "--domain",
                "t1",
                "--realtime",
                "--speed",
                "10",
                "--seed",
                "3",
                "--duration-s",
                "60",
                "--scenario",
                "x.toml",
                "--state-dir",
                "/run/aods",
                "--devices",
                "linux",
                "--time-anchor-ns",
                "123456789",
            ]),
            Some("env".to_string()),
            Some("env.toml".to_string()),
        )
        .expect("valid command line");
        assert_eq!(a.domain, "t1");
        assert_eq!(a.timing, Timing::Realtime { speed: 10.0 });
        assert_eq!(a.seed, Some(3));
        assert_eq!(a.scenario, Some(PathBuf::from("x.toml")));
        assert_eq!(a.state_dir, Some(PathBuf::from("/run/aods")));
        assert_eq!(a.devices, Devices::Linux);
        assert_eq!(a.time_anchor_ns, Some(123_456_789));
        let again = ServiceArgs::parse(&a.to_args(), None, None).expect("round trip");
        assert_eq!(again, a);
    }

    #[test]
    fn bad_values_name_the_flag() {
        for (args, flag) in [
            (vec!["--speed", "0"], "--speed"),
            (vec!["--seed", "abc"], "--seed"),
            (vec!["--duration-s", "-1"], "--duration-s"),
            (vec!["--domain"], "--domain"),
            (vec!["--frobnicate"], "--frobnicate"),
            (vec!["--devices", "radio"], "--devices"),
        ] {
            match ServiceArgs::parse(&strings(&args), None, None) {
                Err(BusError::InvalidArgument { argument, .. }) => assert_eq!(argument, flag),
                other => panic!("{args:?}: expected an error naming {flag}, got {other:?}"),
            }
        }
    }
}
