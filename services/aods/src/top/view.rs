//! How `aods top` shows a [`Snapshot`]: the full-screen terminal view (ratatui) and the JSON
//! object of `--once --json`. Pure: both are tested on made-up snapshots, the view on ratatui's
//! test backend.

use super::collect::{EndReason, EstimateRow, Pacing, ServiceRow, Snapshot, TopicRow};
use ratatui::Frame;
use ratatui::layout::{Constraint, Layout};
use ratatui::style::{Modifier, Style};
use ratatui::text::Line;
use ratatui::widgets::{Block, Cell, Paragraph, Row, Table};
use serde_json::{Value, json};

/// What the view shows besides the snapshot.
#[derive(Debug, Clone, PartialEq)]
pub struct Header<'a> {
    /// The domain watched.
    pub domain: &'a str,
    /// Live nodes of the domain at the last check (this viewer's included).
    pub nodes_alive: Option<usize>,
}

/// A count in the view: `-` before the first report.
fn opt(value: Option<f64>, decimals: usize) -> String {
    value.map_or_else(|| "-".to_string(), |v| format!("{v:.decimals$}"))
}

/// A `Health::start` code, short.
pub fn start_short(code: u8) -> &'static str {
    match ipc_types::StartKind::from_code(code) {
        Some(ipc_types::StartKind::Stateless) => "stateless",
        Some(ipc_types::StartKind::ColdNoCheckpoint) => "cold",
        Some(ipc_types::StartKind::ColdCheckpointRefused) => "cold-refused",
        Some(ipc_types::StartKind::Warm) => "warm",
        None => "unknown",
    }
}

/// The latency columns of one estimate: p50, p99, max (us) in real time, `-` otherwise.
fn latency_cells(row: &EstimateRow, shown: bool) -> [String; 4] {
    if shown {
        [
            row.latency_count.to_string(),
            opt(row.p50_us, 0),
            opt(row.p99_us, 0),
            opt(row.max_us, 0),
        ]
    } else {
        ["-".into(), "-".into(), "-".into(), "-".into()]
    }
}

fn right(text: String) -> Cell<'static> {
    Cell::from(Line::from(text).right_aligned())
}

fn bold_header(names: &[&'static str], right_from: usize) -> Row<'static> {
    Row::new(names.iter().enumerate().map(|(i, &n)| {
        if i >= right_from {
            Cell::from(Line::from(n).right_aligned())
        } else {
            Cell::from(n)
        }
    }))
    .style(Style::default().add_modifier(Modifier::BOLD))
}

fn topic_row(t: &TopicRow) -> Row<'static> {
    Row::new([
        Cell::from(t.name),
        right(format!("{:.1}", t.rate_hz)),
        right(t.samples.to_string()),
        right(t.total.to_string()),
        right(t.lost.to_string()),
        right(opt(t.age_s, 1)),
    ])
}

fn service_row(s: &ServiceRow) -> Row<'static> {
    let h = &s.health;
    let name = if s.name == ipc_types::Stage::Recorder.binary_name() {
        format!("{} (recorder)", s.name)
    } else {
        s.name.clone()
    };
    Row::new([
        Cell::from(name),
        Cell::from(start_short(h.start)),
        right(h.accepted.to_string()),
        right(format!(
            "{}/{}/{}/{}/{}",
            h.rejected_non_finite,
            h.rejected_duplicate,
            h.rejected_time_backwards,
            h.rejected_time_ahead,
            h.rejected_second_producer
        )),
        right(h.input_lost.to_string()),
        right(h.upstream_restarts.to_string()),
        right(h.stale_steps.to_string()),
        right(h.swept_notifications.to_string()),
        right(format!("{}/{}", h.checkpoints_saved, h.checkpoint_failures)),
        right(s.restarts.to_string()),
        right(format!("{:.1}", s.age_s)),
    ])
}

fn estimate_row(name: &'static str, row: &EstimateRow, shown: bool) -> Row<'static> {
    let [n, p50, p99, max] = latency_cells(row, shown);
    Row::new([
        Cell::from(name),
        right(row.count.to_string()),
        right(row.stale.to_string()),
        right(n),
        right(p50),
        right(p99),
        right(max),
    ])
}

/// The title line: domain, pacing, the simulator's step, the window, the nodes.
pub fn title_line(header: &Header<'_>, s: &Snapshot) -> String {
    let pacing = s.pacing.map_or("pacing not known yet", Pacing::name);
    let step = match s.step {
        Some((step, true)) => format!("step {step} (final)"),
        Some((step, false)) => format!("step {step}"),
        None => "no step yet".to_string(),
    };
    let nodes = header
        .nodes_alive
        .map_or_else(String::new, |n| format!("  {n} live nodes"));
    format!(
        "aods top  domain {}  {pacing}  {step}  window {:.2} s{nodes}",
        header.domain, s.window_s
    )
}

/// Draws the whole view of `s` into `frame`.
pub fn render(frame: &mut Frame<'_>, header: &Header<'_>, s: &Snapshot) {
    let topics_height = u16::try_from(s.topics.len())
        .unwrap_or(u16::MAX)
        .saturating_add(3);
    let services_height = u16::try_from(s.services.len().max(1))
        .unwrap_or(u16::MAX)
        .saturating_add(3);
    let [title, topics, services, estimates, footer] = Layout::vertical([
        Constraint::Length(1),
        Constraint::Length(topics_height),
        Constraint::Length(services_height),
        Constraint::Length(5),
        Constraint::Min(1),
    ])
    .areas(frame.area());
    frame.render_widget(
        Paragraph::new(title_line(header, s)).style(Style::default().add_modifier(Modifier::BOLD)),
        title,
    );
    let topic_table = Table::new(
        s.topics.iter().map(topic_row),
        [
            Constraint::Length(20),
            Constraint::Length(9),
            Constraint::Length(7),
            Constraint::Length(9),
            Constraint::Length(6),
            Constraint::Length(7),
        ],
    )
    .header(bold_header(
        &["topic", "rate /s", "window", "total", "lost", "last s"],
        1,
    ))
    .block(Block::bordered().title(" topics: samples received by this viewer "));
    frame.render_widget(topic_table, topics);
    let service_table = Table::new(
        s.services.iter().map(service_row),
        [
            Constraint::Length(23),
            Constraint::Length(12),
            Constraint::Length(9),
            Constraint::Length(14),
            Constraint::Length(6),
            Constraint::Length(6),
            Constraint::Length(7),
            Constraint::Length(6),
            Constraint::Length(10),
            Constraint::Length(8),
            Constraint::Length(5),
        ],
    )
    .header(bold_header(
        &[
            "service", "start", "accepted", "rejected", "lost", "up-rst", "stale", "swept", "ckpt",
            "restarts", "age",
        ],
        2,
    ))
    .block(Block::bordered().title(" services: health reports "));
    frame.render_widget(service_table, services);
    let shown = s.shows_latency();
    let estimate_table = Table::new(
        [
            estimate_row("attitude_estimate", &s.attitude, shown),
            estimate_row("orbit_estimate", &s.orbit, shown),
        ],
        [
            Constraint::Length(20),
            Constraint::Length(9),
            Constraint::Length(6),
            Constraint::Length(9),
            Constraint::Length(10),
            Constraint::Length(10),
            Constraint::Length(10),
        ],
    )
    .header(bold_header(
        &[
            "estimate", "window", "stale", "latency", "p50 us", "p99 us", "max us",
        ],
        1,
    ))
    .block(Block::bordered().title(if shown {
        " estimates of the window: latency = published - truth of the step "
    } else {
        " estimates of the window: latency only in real time "
    }));
    frame.render_widget(estimate_table, estimates);
    frame.render_widget(
        Paragraph::new(
            "q or Ctrl-C quits; rejected = non-finite/duplicate/backwards/ahead/second producer",
        ),
        footer,
    );
}

fn estimate_json(row: &EstimateRow) -> Value {
    json!({
        "count": row.latency_count,
        "p50": row.p50_us,
        "p99": row.p99_us,
        "max": row.max_us,
    })
}

/// The JSON object of `--once --json`.
pub fn json(header: &Header<'_>, s: &Snapshot, ended: Option<EndReason>) -> Value {
    let topics: Vec<Value> = s
        .topics
        .iter()
        .map(|t| {
            json!({
                "name": t.name,
                "rate_hz": t.rate_hz,
                "samples": t.samples,
                "lost": t.lost,
                "last_s": t.age_s,
            })
        })
        .collect();
    let services: serde_json::Map<String, Value> = s
        .services
        .iter()
        .map(|row| {
            let h = &row.health;
            let mut counters = crate::run::health_json(h);
            if let Value::Object(keys) = &mut counters {
                keys.extend([
                    ("stage".to_string(), json!(h.stage)),
                    ("restarts".to_string(), json!(row.restarts)),
                    ("producer_instance_id".to_string(), json!(row.instance)),
                    ("last_s".to_string(), json!(row.age_s)),
                ]);
            }
            (row.name.clone(), counters)
        })
        .collect();
    json!({
        "domain": header.domain,
        "window_s": s.window_s,
        "pacing": s.pacing.map(Pacing::name),
        "step": s.step.map(|(step, _)| step),
        "nodes_alive": header.nodes_alive,
        "topics": topics,
        "services": services,
        "estimates": {
            "attitude": { "count": s.attitude.count, "stale": s.attitude.stale },
            "orbit": { "count": s.orbit.count, "stale": s.orbit.stale },
        },
        "latency_us": s.shows_latency().then(|| json!({
            "attitude": estimate_json(&s.attitude),
            "orbit": estimate_json(&s.orbit),
        })),
        "ended": ended.map(EndReason::text),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use ipc_types::Health;
    use ratatui::Terminal;
    use ratatui::backend::TestBackend;

    fn snapshot(pacing: Option<Pacing>) -> Snapshot {
        let topic = |name, samples| TopicRow {
            name,
            samples,
            rate_hz: samples as f64 / 2.0,
            total: samples * 3,
            lost: 0,
            age_s: Some(0.05),
        };
        let estimate = EstimateRow {
            count: 20,
            stale: 1,
            latency_count: 19,
            p50_us: Some(812.4),
            p99_us: Some(1904.0),
            max_us: Some(2210.0),
        };
        Snapshot {
            window_s: 2.0,
            pacing,
            topics: vec![topic("raw/sun_sensors", 20), topic("attitude_estimate", 20)],
            services: vec![ServiceRow {
                name: "aods-attitude-ukf".to_string(),
                health: Health {
                    stage: 3,
                    accepted: 4321,
                    rejected_duplicate: 2,
                    start: 3,
                    checkpoints_saved: 77,
                    ..Health::default()
                },
                restarts: 1,
                instance: 0xabc,
                age_s: 0.1,
            }],
            attitude: estimate,
            orbit: EstimateRow {
                count: 0,
                stale: 0,
                latency_count: 0,
                p50_us: None,
                p99_us: None,
                max_us: None,
            },
            step: Some((41, false)),
        }
    }

    fn screen(s: &Snapshot) -> String {
        let mut terminal = Terminal::new(TestBackend::new(120, 40)).expect("test terminal");
        let header = Header {
            domain: "bench",
            nodes_alive: Some(7),
        };
        terminal
            .draw(|frame| render(frame, &header, s))
            .expect("draw");
        let buffer = terminal.backend().buffer();
        (0..buffer.area.height)
            .map(|y| {
                (0..buffer.area.width)
                    .map(|x| buffer[(x, y)].symbol())
                    .collect::<String>()
                    .trim_end()
                    .to_string()
            })
            .collect::<Vec<_>>()
            .join("\n")
    }

    #[test]
    fn the_view_shows_rates_health_and_latency() {
        let text = screen(&snapshot(Some(Pacing::RealTime)));
        assert!(
            text.contains(
                "aods top  domain bench  real time  step 41  window 2.00 s  7 live nodes"
            ),
            "{text}"
        );
        // The line that starts (after the border) with `start`, its blanks squeezed.
        let row = |start: &str| {
            text.lines()
                .map(|l| l.split_whitespace().collect::<Vec<_>>().join(" "))
                .find(|l| l.starts_with(&format!("│{start}")))
                .unwrap_or_else(|| panic!("{start} in {text}"))
        };
        assert_eq!(
            row("raw/sun_sensors"),
            "│raw/sun_sensors 10.0 20 60 0 0.1 │"
        );
        assert_eq!(
            row("aods-attitude-ukf"),
            "│aods-attitude-ukf warm 4321 0/2/0/0/0 0 0 0 0 77/0 1 0.1 │"
        );
        assert_eq!(
            row("attitude_estimate 20 1"),
            "│attitude_estimate 20 1 19 812 1904 2210 │"
        );
        assert_eq!(row("orbit_estimate"), "│orbit_estimate 0 0 0 - - - │");
    }

    #[test]
    fn in_lockstep_the_view_shows_no_latency() {
        let text = screen(&snapshot(Some(Pacing::Lockstep)));
        assert!(text.contains("domain bench  lockstep  step 41"), "{text}");
        let line = text
            .lines()
            .find(|l| l.contains("attitude_estimate 20") || l.contains("attitude_estimate    "))
            .map(|l| l.split_whitespace().collect::<Vec<_>>().join(" "));
        assert!(
            text.lines()
                .map(|l| l.split_whitespace().collect::<Vec<_>>().join(" "))
                .any(|l| l == "│attitude_estimate 20 1 - - - - │"),
            "{line:?} in {text}"
        );
    }

    #[test]
    fn the_json_has_topics_services_and_latency_only_in_real_time() {
        let header = Header {
            domain: "bench",
            nodes_alive: Some(7),
        };
        let v = json(&header, &snapshot(Some(Pacing::RealTime)), None);
        assert_eq!(v["domain"], "bench");
        assert_eq!(v["window_s"], 2.0);
        assert_eq!(v["pacing"], "real time");
        assert_eq!(v["topics"][0]["name"], "raw/sun_sensors");
        assert_eq!(v["topics"][0]["rate_hz"], 10.0);
        assert_eq!(v["topics"][0]["samples"], 20);
        let ukf = &v["services"]["aods-attitude-ukf"];
        assert_eq!(ukf["accepted"], 4321);
        assert_eq!(ukf["rejected_duplicate"], 2);
        assert_eq!(ukf["start"], "warm");
        assert_eq!(ukf["restarts"], 1);
        assert_eq!(v["latency_us"]["attitude"]["count"], 19);
        assert_eq!(v["latency_us"]["attitude"]["p50"], 812.4);
        assert_eq!(v["latency_us"]["orbit"]["p99"], Value::Null);
        assert_eq!(v["estimates"]["attitude"]["stale"], 1);
        assert_eq!(v["ended"], Value::Null);
        let lockstep = json(
            &header,
            &snapshot(Some(Pacing::Lockstep)),
            Some(EndReason::FinalStep),
        );
        assert_eq!(lockstep["latency_us"], Value::Null);
        assert_eq!(lockstep["ended"], "the simulator sent its final step");
    }

    #[test]
    fn start_kinds_have_short_names() {
        assert_eq!(start_short(0), "stateless");
        assert_eq!(start_short(1), "cold");
        assert_eq!(start_short(2), "cold-refused");
        assert_eq!(start_short(3), "warm");
        assert_eq!(start_short(7), "unknown");
    }
}
