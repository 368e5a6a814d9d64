//! The console answer: headline lines (moment, collision, alert and lead time, fault with its
//! evidence, manoeuvres), a compact table for the actor the query is about, one line per other
//! nearby actor, and the counterfactuals. Renders to a `String`.

use super::report::{ActorRow, ActorTimeline, MomentKind, QueryReport};
use std::fmt::Write as _;

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map(|x| format!("{x:.digits$}"))
        .unwrap_or_else(|| "–".into())
}

fn rss(r: &ActorRow) -> &'static str {
    match (r.long_safe, r.lat_safe) {
        (true, true) => "safe",
        (false, true) => "lon!",
        (true, false) => "lat!",
        (false, false) => "DANGER",
    }
}

fn moment_line(r: &QueryReport) -> String {
    let m = &r.moment;
    let n = || format!("{} of {}", m.number.unwrap_or(0), m.of.unwrap_or(0));
    match m.kind {
        MomentKind::Time => format!("moment:    t = {:.3} s (--at), ego {}", m.t, r.ego_id),
        MomentKind::Collision => format!(
            "moment:    collision {} at t = {:.3} s, ego {} and actor {}",
            n(),
            m.t,
            r.ego_id,
            r.focus_id
                .map(|f| f.to_string())
                .unwrap_or_else(|| "?".into())
        ),
        MomentKind::Event => {
            let e = m.event.as_ref();
            format!(
                "moment:    event {}: {} of ego {} with actor {} ({:.2}–{:.2} s); centred on t = {:.3} s",
                n(),
                e.map(|e| e.kind.as_str()).unwrap_or("?"),
                r.ego_id,
                e.map(|e| e.other_id).unwrap_or(0),
                e.map(|e| e.start_t).unwrap_or(0.0),
                e.map(|e| e.end_t).unwrap_or(0.0),
                m.t
            )
        }
    }
}

/// " and at the alert start at 27.30 s" when the timeline has rows between its grid steps
/// (alert starts that `scan` placed between them).
fn off_grid_note(r: &QueryReport) -> String {
    let step = r.window.step_s;
    let extra: Vec<String> = r
        .ego
        .rows
        .iter()
        .filter(|e| super::timeline::off_grid(e.t, step))
        .map(|e| format!("{:.2} s", e.t))
        .collect();
    match extra.len() {
        0 => String::new(),
        1 => format!(", and at the alert start at {}", extra[0]),
        _ => format!(", and at the alert starts at {}", extra.join(", ")),
    }
}

fn headline(r: &QueryReport, out: &mut String) {
    let _ = writeln!(out, "query:     {}", r.log);
    let _ = writeln!(out, "{}", moment_line(r));
    let _ = writeln!(
        out,
        "window:    {:.2}–{:.2} s every {:.2} s{}; scorer {} (alert when the score is above {:.2}, predicts contact ~{:.1} s ahead)",
        r.window.start_t,
        r.window.end_t,
        r.window.step_s,
        off_grid_note(r),
        r.scorer,
        r.threshold,
        r.lead_s
    );
    match &r.collision {
        Some(c) => {
            let _ = writeln!(
                out,
                "collision: t = {:.3} s with actor {}, relative speed {:.1} m/s, closing at {:.1} m/s (ego {:.1} m/s, actor {:.1} m/s just before)",
                c.t, c.other_id, c.impact_speed_mps, c.closing_speed_mps, c.ego_speed_mps, c.other_speed_mps
            );
            let dv = |v: Option<f64>| v.map_or("–".to_string(), |v| format!("{v:.1} m/s"));
            let _ = writeln!(
                out,
                "  delta-v across the impact: ego {}, actor {}{}",
                dv(c.ego_delta_v_mps),
                dv(c.other_delta_v_mps),
                if c.between_samples {
                    " (the impact falls between two samples: no sample shows the boxes \
                     overlapping; touch and velocity change measured across the interval)"
                } else if c.recorded_impact {
                    ""
                } else {
                    " (no recorded impact: the boxes touch only when smoothed or interpolated)"
                }
            );
        }
        None => {
            let _ = writeln!(out, "collision: none in the window");
        }
    }
    match &r.alert {
        Some(a) => {
            let lead = a
                .lead_time_s
                .map(|l| format!(" — {l:.2} s before contact"))
                .unwrap_or_default();
            let _ = writeln!(
                out,
                "alert:     fired at {:.2} s for actor {}{lead}; peak score {:.3} at {:.2} s, alerting until {:.2} s{}",
                a.start_t, a.other_id, a.peak_score, a.peak_t, a.end_t,
                a.source.map(|s| format!("; raised by: {s}")).unwrap_or_default()
            );
        }
        None => {
            let _ = writeln!(
                out,
                "alert:     none (no window scored above the threshold)"
            );
        }
    }
    if let Some(f) = &r.fault {
        let who = match f.at_fault_id {
            Some(id) => format!("{} (actor {id})", f.at_fault.to_uppercase()),
            None => f.at_fault.to_uppercase(),
        };
        let _ = writeln!(
            out,
            "fault:     {who}, rule {} (judged at the {} with actor {})",
            f.rule, f.source, f.other_id
        );
        let _ = writeln!(out, "evidence:  {}", f.evidence);
    }
    manoeuvres(r, out);
}

fn manoeuvres(r: &QueryReport, out: &mut String) {
    let mut items = Vec::new();
    let name = |id: u64| {
        if id == r.ego_id {
            "ego".to_string()
        } else {
            format!("actor {id}")
        }
    };
    let all = std::iter::once((&r.ego.lane_changes, &r.ego.hard_brakes))
        .chain(r.actors.iter().map(|a| (&a.lane_changes, &a.hard_brakes)));
    for (lcs, hbs) in all {
        for lc in lcs {
            items.push(format!(
                "{} lane {:+}→{:+} {:.2}–{:.2} s (line crossed {:.2} s, {:.2} m/s sideways)",
                name(lc.actor_id),
                lc.from_lane,
                lc.to_lane,
                lc.start_t,
                lc.end_t,
                lc.cross_t,
                lc.peak_lat_speed_mps
            ));
        }
        for hb in hbs {
            items.push(format!(
                "{} hard braking {:.2}–{:.2} s (peak {:.1} m/s²)",
                name(hb.actor_id),
                hb.start_t,
                hb.end_t,
                hb.peak_decel_mps2
            ));
        }
    }
    if items.is_empty() {
        let _ = writeln!(
            out,
            "manoeuvres: no lane changes or hard braking in the window"
        );
    }
    for (i, it) in items.iter().enumerate() {
        let head = if i == 0 { "manoeuvres:" } else { "           " };
        let _ = writeln!(out, "{head} {it}");
    }
}

fn table(a: &ActorTimeline, out: &mut String) {
    let _ = writeln!(
        out,
        "{:>7} {:>4} {:>7} {:>6} {:>6} {:>7} {:>7} {:>6} {:>6} {:>5} {:>7} {:>6} {:>6} {:>5}",
        "t s",
        "lane",
        "Δs m",
        "Δd m",
        "gap m",
        "gap_lon",
        "gap_lat",
        "dv_lon",
        "dv_lat",
        "TTC s",
        "dmin_lon",
        "dmin_lat",
        "RSS",
        "score"
    );
    for r in &a.rows {
        let score = match r.score {
            Some(s) if r.alert => format!("{s:.2}!"),
            Some(s) => format!("{s:.2}"),
            None => "–".into(),
        };
        let _ = writeln!(
            out,
            "{:>7.2} {:>+4} {:>7.1} {:>6.2} {:>6.2} {:>7.2} {:>7.2} {:>6.2} {:>6.2} {:>5} {:>7.1} {:>6.2} {:>6} {:>5}",
            r.t,
            r.lane,
            r.ds_m,
            r.dd_m,
            r.gap_m,
            r.gap_long_m,
            r.gap_lat_m,
            r.rel_v_long_mps,
            r.rel_v_lat_mps,
            opt(r.ttc_s, 2),
            r.d_min_long_m,
            r.d_min_lat_m,
            rss(r),
            score
        );
    }
    let _ = writeln!(
        out,
        "        (lane relative to the ego's lane at the window start, + = left; Δs/Δd and dv: actor − ego along/across the road; RSS: safe, lon!/lat! one distance unsafe, DANGER both; ! score ≥ threshold)"
    );
}

fn summary_line(a: &ActorTimeline) -> String {
    format!(
        "  actor {}: min gap {} m at {} s, min TTC {} s, peak score {}, {} lane change(s), {} hard braking",
        a.actor_id,
        opt(a.min_gap_m, 2),
        opt(a.min_gap_t, 2),
        opt(a.min_ttc_s, 2),
        opt(a.peak_score, 2),
        a.lane_changes.len(),
        a.hard_brakes.len()
    )
}

/// The pre-crash record, every 0.5 s (all samples in `--json`).
fn pre_crash(r: &QueryReport, out: &mut String) {
    let Some(p) = &r.pre_crash else { return };
    let _ = writeln!(
        out,
        "\npre-crash record ({:.0} s before the impact at {:.3} s; conditioned | recorded; braking = decel ≥ {} m/s²):",
        p.record_s,
        p.impact_t,
        super::precrash::BRAKING_DECEL_MPS2
    );
    for v in &p.vehicles {
        let who = if v.actor_id == r.ego_id {
            "ego"
        } else {
            "actor"
        };
        let _ = writeln!(
            out,
            "  {who} {}: braking {}{}",
            v.actor_id,
            v.braking_onset_t
                .map_or("never in the record".to_string(), |t| format!(
                    "from {t:.2} s ({:.2} s before the impact)",
                    p.impact_t - t
                )),
            if v.braking_at_impact {
                ", still braking at the impact"
            } else {
                ""
            }
        );
        let _ = writeln!(
            out,
            "    {:>6} {:>13} {:>15} {:>15} {:>13} {:>5}",
            "t−tc s", "speed m/s", "accel m/s²", "yaw rate rad/s", "in lane m", "brake"
        );
        let f1 = |x: Option<f64>, p: usize| x.map_or("–".to_string(), |v| format!("{v:.p$}"));
        for row in super::precrash::every_half_second(&v.rows) {
            let _ = writeln!(
                out,
                "    {:>6.2} {:>13} {:>15} {:>15} {:>13} {:>5}",
                row.t_to_impact_s,
                format!("{:.1} | {:.1}", row.speed_mps, row.raw_speed_mps),
                format!("{:.1} | {}", row.accel_mps2, f1(row.raw_accel_mps2, 1)),
                format!(
                    "{} | {}",
                    f1(row.yaw_rate_radps, 2),
                    f1(row.raw_yaw_rate_radps, 2)
                ),
                format!("{:.2} | {:.2}", row.lane_offset_m, row.raw_lane_offset_m),
                if row.braking { "yes" } else { "" }
            );
        }
    }
}

/// The grid of braking counterfactuals: one row per deceleration, one column per delay.
fn braking_grid(cells: &[super::braking::BrakingCell], out: &mut String) {
    if cells.is_empty() {
        return;
    }
    let mut delays: Vec<f64> = cells.iter().map(|c| c.delay_s).collect();
    delays.sort_by(f64::total_cmp);
    delays.dedup();
    let mut decels: Vec<f64> = cells.iter().map(|c| c.decel_mps2).collect();
    decels.sort_by(f64::total_cmp);
    decels.dedup();
    let _ = writeln!(
        out,
        "    braking grid (never less than the ego's recorded braking; cell: avoided, or impact speed m/s and share of impact energy saved):"
    );
    let head: Vec<String> = delays
        .iter()
        .map(|d| format!("{:>18}", format!("+{d:.1} s")))
        .collect();
    let _ = writeln!(out, "    {:>10}{}", "", head.join(""));
    for a in decels {
        let row: Vec<String> = delays
            .iter()
            .map(|&d| {
                let c = cells.iter().find(|c| c.decel_mps2 == a && c.delay_s == d);
                let text = match c {
                    Some(c) if c.avoided => "avoided".to_string(),
                    Some(c) => format!(
                        "{} m/s, {}",
                        opt(c.impact_speed_mps, 1),
                        c.energy_saved
                            // `+ 0.0` turns a rounded -0 (a saving of less than
                            // 0.5 %, either way) into 0.
                            .map_or("–".into(), |e| format!(
                                "{:.0} %",
                                (100.0 * e).round() + 0.0
                            ))
                    ),
                    None => "–".into(),
                };
                format!("{text:>18}")
            })
            .collect();
        let _ = writeln!(out, "    {:>10}{}", format!("{a:.0} m/s²"), row.join(""));
    }
}

fn counterfactuals(r: &QueryReport, out: &mut String) {
    let Some(c) = &r.counterfactuals else { return };
    let _ = writeln!(out, "\ncounterfactuals — {}", c.label);
    match (&c.braking, &c.braking_skipped) {
        (Some(b), _) => {
            let head = format!(
                "braking at {:.1} m/s² from {:.2} s (alert at {:.2} s + {:.2} s delay)",
                b.decel_mps2, b.brake_from_t, b.alert_t, b.delay_s
            );
            let verdict = match (b.collision_t, b.collision_with) {
                (Some(t), Some(w)) => format!(
                    "STILL COLLIDES with actor {w} at {t:.2} s, closing at {} m/s (recorded: {:.2} s)",
                    opt(b.impact_speed_mps, 1),
                    b.recorded_collision_t
                ),
                _ => format!(
                    "AVOIDED — min gap {:.2} m to actor {} at {:.2} s (checked until {:.2} s)",
                    b.min_gap_m, b.min_gap_with, b.min_gap_t, b.horizon_end_t
                ),
            };
            let _ = writeln!(
                out,
                "  had the ego braked at the first alert: {head}: {verdict}"
            );
            if b.recorded_decel_at_brake_mps2 >= 0.9 * b.decel_mps2 {
                let _ = writeln!(
                    out,
                    "    (the ego was already braking at {:.1} m/s² then: try a harder --brake-decel)",
                    b.recorded_decel_at_brake_mps2
                );
            }
            let _ = writeln!(
                out,
                "    ego speed at the recorded contact time {:.2} s: {:.1} m/s instead of {:.1} m/s{}",
                b.recorded_collision_t,
                b.braking_speed_at_collision_mps,
                b.recorded_speed_at_collision_mps,
                b.ego_stop_t.map(|t| format!("; stopped at {t:.2} s")).unwrap_or_default()
            );
            braking_grid(&c.braking_grid, out);
        }
        (None, Some(why)) => {
            let _ = writeln!(
                out,
                "  had the ego braked at the first alert: not computed — {why}"
            );
        }
        _ => {}
    }
    match (&c.perturbation, &c.perturbation_skipped) {
        (Some(p), _) => {
            let _ = writeln!(
                out,
                "  smallest change to actor {}'s recorded motion that avoids contact ({}; CE seed {}, {} rollouts, every gap ≥ {:.2} m until {:.2} s):",
                p.actor_id, p.why, p.seed, p.rollouts, p.clearance_m, p.horizon_end_t
            );
            for f in &p.families {
                let text = match &f.found {
                    Some(x) => format!(
                        "{} — min gap then {:.2} m (to actor {} at {:.2} s)",
                        x.description, x.min_gap_m, x.min_gap_with, x.min_gap_t
                    ),
                    None => {
                        "no change of this kind within the searched range avoids contact".into()
                    }
                };
                let mark = if p.smallest.as_deref() == Some(f.family.as_str()) {
                    "*"
                } else {
                    " "
                };
                let _ = writeln!(out, "   {mark}{:<22} {text}", f.family);
            }
            if p.smallest.is_some() {
                let _ = writeln!(out, "    (* the smallest: 1 s of delay ≈ 0.5 m sideways ≈ 2 m/s ≈ 5 m along the road)");
            }
            let singles: Vec<String> = p
                .families
                .iter()
                .filter(|f| f.family != "combined")
                .filter_map(|f| f.found.as_ref())
                .map(|x| format!("{} (min gap then {:.2} m)", x.description, x.min_gap_m))
                .collect();
            if !singles.is_empty() {
                let _ = writeln!(
                    out,
                    "  in short: actor {} {} would have avoided contact (kinematic estimate)",
                    p.actor_id,
                    singles.join(", or ")
                );
            }
        }
        (None, Some(why)) => {
            let _ = writeln!(out, "  smallest avoiding change: not computed — {why}");
        }
        _ => {}
    }
}

/// The whole console answer.
pub fn render(r: &QueryReport) -> String {
    let mut out = String::new();
    headline(r, &mut out);
    match r.focus() {
        Some(f) => {
            let _ = writeln!(
                out,
                "\nactor {} (the actor this query is about)",
                f.actor_id
            );
            table(f, &mut out);
        }
        None => {
            let _ = writeln!(out, "\nno other actor near the ego in the window");
        }
    }
    let rest: Vec<&ActorTimeline> = r
        .actors
        .iter()
        .filter(|a| Some(a.actor_id) != r.focus_id)
        .collect();
    if !rest.is_empty() {
        let _ = writeln!(out, "\nother actors near the ego:");
        for a in rest {
            let _ = writeln!(out, "{}", summary_line(a));
        }
    }
    pre_crash(r, &mut out);
    counterfactuals(r, &mut out);
    for n in &r.notes {
        let _ = writeln!(out, "note: {n}");
    }
    out
}
