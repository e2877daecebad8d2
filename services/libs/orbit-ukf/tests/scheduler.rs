//! GPS power-duty scheduler as a pure state machine (no filter): budget accounting,
//! window timing, the covariance-driven decision and input validation.

use astro::time::Epoch;
use orbit_ukf::{
    GpsScheduler, OrbitError, PowerCommand, PowerPolicy, ReceiverConfig, SchedulerConfig,
};

const DAY_S: f64 = 86_400.0;

fn receiver() -> ReceiverConfig {
    ReceiverConfig {
        power_w: 1.0,
        ttff_s: 35.0,
        fix_interval_s: 1.0,
    }
}

fn config(policy: PowerPolicy) -> SchedulerConfig {
    SchedulerConfig {
        receiver: receiver(),
        policy,
        duty_budget: 0.10,
        orbit_period_s: 5802.0,
    }
}

fn t0() -> Epoch {
    Epoch::from_utc_iso("2026-03-20T00:00:00Z").expect("valid date")
}

#[test]
fn fixed_interval_never_exceeds_the_budget_over_a_day() {
    let policy = PowerPolicy::FixedInterval {
        period_s: 900.0,
        fixes_per_window: 50,
    };
    let mut s = GpsScheduler::new(config(policy), t0()).expect("valid");
    assert_eq!(s.window_s(), 85.0);
    // Drive at every scheduled event and, in between, at an irregular 7 s cadence: the
    // accounting must not depend on the caller's cadence.
    let end = t0().plus_seconds(DAY_S);
    let mut t = t0();
    let mut previous = PowerCommand::Off;
    let mut switch_ons = Vec::new();
    while t < end {
        let command = s.step(t, None).expect("step");
        if command == PowerCommand::On && previous == PowerCommand::Off {
            switch_ons.push(t.seconds_since(t0()));
        }
        previous = command;
        let r = s.report();
        // Token-bucket guarantee: on-time <= one window + budget * elapsed (1 us rounding).
        assert!(
            r.on_time_s <= s.window_s() + 0.10 * r.elapsed_s + 1e-6,
            "{r:?}"
        );
        t = s.next_event().min(t.plus_seconds(7.0)).min(end);
    }
    s.step(end, None).expect("step");
    let r = s.report();
    // 96 windows inside the day, and the 97th opens at exactly t0 + 1 day (no on-time yet).
    assert_eq!(r.windows, 97);
    assert_eq!(s.command(), PowerCommand::On);
    assert_eq!(switch_ons.len(), 96);
    for (k, start) in switch_ons.iter().enumerate() {
        assert!(
            (start - 900.0 * k as f64).abs() < 1e-6,
            "window {k} at {start} s"
        );
    }
    // 96 windows of 85 s in a day: 8160 s, duty 0.0944 <= 0.10.
    assert!((r.on_time_s - 96.0 * 85.0).abs() < 1e-6, "{r:?}");
    assert!(r.duty_cycle <= 0.10);
    let expected_wh = r.duty_cycle * 1.0 * 5802.0 / 3600.0;
    assert!((r.energy_per_orbit_wh - expected_wh).abs() < 1e-12);
    println!(
        "policy (a) T = 900 s: duty {:.4}, {:.4} W h per orbit",
        r.duty_cycle, r.energy_per_orbit_wh
    );
}

#[test]
fn fixed_interval_over_budget_is_refused() {
    // 85 s every 600 s is 14 %.
    let policy = PowerPolicy::FixedInterval {
        period_s: 600.0,
        fixes_per_window: 50,
    };
    match GpsScheduler::new(config(policy), t0()) {
        Err(OrbitError::DutyBudgetExceeded { duty, budget }) => {
            assert!((duty - 85.0 / 600.0).abs() < 1e-12);
            assert_eq!(budget, 0.10);
        }
        other => panic!("expected DutyBudgetExceeded, got {other:?}"),
    }
}

#[test]
fn covariance_driven_powers_on_only_above_threshold_and_respects_the_budget() {
    let policy = PowerPolicy::CovarianceDriven {
        sigma_threshold_m: 500.0,
        fixes_per_window: 10,
        decision_interval_s: 60.0,
    };
    let mut s = GpsScheduler::new(config(policy), t0()).expect("valid");
    assert_eq!(s.lookahead_s(), 60.0 + 45.0);
    // Below the threshold: stays off.
    assert_eq!(s.step(t0(), Some(100.0)), Ok(PowerCommand::Off));
    // Between decision ticks the sigma is not needed and nothing changes.
    assert_eq!(s.step(t0().plus_seconds(30.0), None), Ok(PowerCommand::Off));
    // At the tick it is needed.
    assert_eq!(
        s.step(t0().plus_seconds(60.0), None),
        Err(OrbitError::MissingPrediction)
    );
    assert_eq!(
        s.step(t0().plus_seconds(60.0), Some(f64::NAN)),
        Err(OrbitError::NonFiniteInput {
            what: "predicted sigma"
        })
    );
    assert_eq!(
        s.step(t0().plus_seconds(60.0), Some(600.0)),
        Ok(PowerCommand::On)
    );
    assert_eq!(s.next_event(), t0().plus_seconds(105.0));
    assert_eq!(
        s.step(t0().plus_seconds(105.0), None),
        Ok(PowerCommand::Off)
    );
    assert!((s.report().on_time_s - 45.0).abs() < 1e-9);

    // A filter that always wants a fix (threshold never met) is held to the budget.
    let mut greedy = GpsScheduler::new(config(policy), t0()).expect("valid");
    let mut t = t0();
    let end = t0().plus_seconds(DAY_S);
    while t < end {
        greedy.step(t, Some(1e9)).expect("step");
        let r = greedy.report();
        assert!(
            r.on_time_s <= greedy.window_s() + 0.10 * r.elapsed_s + 1e-6,
            "{r:?}"
        );
        t = greedy.next_event().min(end);
    }
    greedy.step(end, Some(1e9)).expect("step");
    let r = greedy.report();
    assert!(r.duty_cycle <= 0.10 + greedy.window_s() / DAY_S, "{r:?}");
    assert!(r.duty_cycle > 0.09, "budget should be nearly used: {r:?}");
}

#[test]
fn time_backwards_and_bad_config_are_rejected() {
    let policy = PowerPolicy::FixedInterval {
        period_s: 900.0,
        fixes_per_window: 50,
    };
    let mut s = GpsScheduler::new(config(policy), t0()).expect("valid");
    s.step(t0().plus_seconds(10.0), None).expect("step");
    let before = s.report();
    assert!(matches!(
        s.step(t0().plus_seconds(5.0), None),
        Err(OrbitError::TimeBackwards { .. })
    ));
    assert_eq!(s.report(), before);
    let mut bad = config(policy);
    bad.receiver.ttff_s = f64::NAN;
    assert_eq!(
        GpsScheduler::new(bad, t0()).err(),
        Some(OrbitError::InvalidConfig {
            field: "receiver.ttff_s"
        })
    );
    let mut bad = config(policy);
    bad.duty_budget = 0.0;
    assert_eq!(
        GpsScheduler::new(bad, t0()).err(),
        Some(OrbitError::InvalidConfig {
            field: "duty_budget"
        })
    );
    let zero_fixes = PowerPolicy::FixedInterval {
        period_s: 900.0,
        fixes_per_window: 0,
    };
    assert_eq!(
        GpsScheduler::new(config(zero_fixes), t0()).err(),
        Some(OrbitError::InvalidConfig {
            field: "policy.fixes_per_window"
        })
    );
}

#[test]
fn fixed_interval_catches_up_after_skipped_periods_on_the_slot_grid() {
    let policy = PowerPolicy::FixedInterval {
        period_s: 900.0,
        fixes_per_window: 50,
    };
    let mut s = GpsScheduler::new(config(policy), t0()).expect("valid");
    assert_eq!(s.step(t0(), None), Ok(PowerCommand::On));
    assert_eq!(s.step(t0().plus_seconds(85.0), None), Ok(PowerCommand::Off));
    // The caller skips 11 slots: at t0 + 3 h + 100 s a (late) window opens at once, and the
    // next one is back on the t0 + k 900 s grid, at k = 13 (11 700 s).
    let late = t0().plus_seconds(3.0 * 3600.0 + 100.0);
    assert_eq!(s.step(late, None), Ok(PowerCommand::On));
    assert_eq!(s.next_event(), late.plus_seconds(85.0));
    assert_eq!(s.step(late.plus_seconds(85.0), None), Ok(PowerCommand::Off));
    assert_eq!(s.next_event(), t0().plus_seconds(11_700.0));
    assert_eq!(s.report().windows, 2);
}

#[test]
fn catch_up_is_constant_time_however_many_periods_were_skipped() {
    // A 100 us period (window 2 us: duty 0.02) and a 95-year gap between calls: 3e13 skipped
    // slots, which a period-by-period catch-up would take hours to walk. The next slot must
    // be the first grid point after the call, within one period of it.
    let tiny = SchedulerConfig {
        receiver: ReceiverConfig {
            power_w: 1.0,
            ttff_s: 1e-6,
            fix_interval_s: 1e-6,
        },
        policy: PowerPolicy::FixedInterval {
            period_s: 1e-4,
            fixes_per_window: 1,
        },
        duty_budget: 0.10,
        orbit_period_s: 5802.0,
    };
    let mut s = GpsScheduler::new(tiny, t0()).expect("valid");
    assert_eq!(s.step(t0(), None), Ok(PowerCommand::On));
    let far = t0().plus_seconds(3.0e9 + 0.123_456_7);
    assert_eq!(s.step(far, None), Ok(PowerCommand::On));
    assert_eq!(s.step(far.plus_seconds(2e-6), None), Ok(PowerCommand::Off));
    let next = s.next_event();
    let ahead_s = next.seconds_since(far);
    assert!(
        ahead_s > 0.0 && ahead_s <= 1e-4,
        "next slot {ahead_s} s after the call"
    );
    // Exactly on the grid: a whole number of 100 000 ns periods after t0.
    assert_eq!((next.tai_ns() - t0().tai_ns()) % 100_000, 0);
}

/// A warm restart: a scheduler resumed from another's state at any moment (mid-window, between
/// windows, at a decision tick) gives the same commands and duty figures from then on, to the
/// bit, under both policies; a state no scheduler can be in is refused, naming the field.
#[test]
fn resumed_scheduler_continues_exactly_and_impossible_states_are_refused() {
    use orbit_ukf::SchedulerState;
    let policies = [
        PowerPolicy::FixedInterval {
            period_s: 900.0,
            fixes_per_window: 50,
        },
        PowerPolicy::CovarianceDriven {
            sigma_threshold_m: 50.0,
            fixes_per_window: 30,
            decision_interval_s: 60.0,
        },
    ];
    // A sigma that crosses the threshold now and then, a deterministic function of time.
    let sigma_at = |t: Epoch| 40.0 + 20.0 * (t.seconds_since(t0()) / 700.0).sin();
    for policy in policies {
        let mut original = GpsScheduler::new(config(policy), t0()).expect("valid");
        let mut resumed: Option<GpsScheduler> = None;
        for k in 0..7_200u32 {
            let t = t0().plus_seconds(f64::from(k));
            let sigma = Some(sigma_at(t));
            let a = original.step(t, sigma).expect("step");
            if let Some(r) = resumed.as_mut() {
                assert_eq!(r.step(t, sigma).expect("step"), a, "{policy:?} at {k} s");
                assert_eq!(r.report(), original.report(), "{policy:?} at {k} s");
                assert_eq!(r.next_event(), original.next_event());
            }
            // Resume at every 997th second: mid-window and off-window moments both occur.
            if k % 997 == 0 {
                resumed =
                    Some(GpsScheduler::resume(config(policy), &original.state()).expect("resumes"));
            }
        }
        assert!(original.report().windows > 2, "{:?}", original.report());
    }

    let policy = policies[0];
    let mut s = GpsScheduler::new(config(policy), t0()).expect("valid");
    s.step(t0().plus_seconds(100.0), None).expect("step");
    let good = s.state();
    let bad: [(SchedulerState, &str); 5] = [
        (
            SchedulerState {
                last: t0().plus_seconds(-1.0),
                ..good
            },
            "last step",
        ),
        (
            SchedulerState {
                credit_s: f64::NAN,
                ..good
            },
            "credit",
        ),
        (
            SchedulerState {
                credit_s: 1e9,
                ..good
            },
            "credit",
        ),
        (
            SchedulerState {
                on_time_s: 1e9,
                ..good
            },
            "on-time",
        ),
        (
            SchedulerState {
                on_since: Some(t0().plus_seconds(1e6)),
                ..good
            },
            "window start",
        ),
    ];
    for (state, field) in bad {
        match GpsScheduler::resume(config(policy), &state) {
            Err(OrbitError::InvalidState { what }) => assert!(what.contains(field), "{what}"),
            other => panic!("{state:?}: expected a refusal naming {field}, got {other:?}"),
        }
    }
}
