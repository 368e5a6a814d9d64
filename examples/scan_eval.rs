//! Evaluates scanning on a fresh seeded set of simulator scenarios with known truth (cut-in
//! collisions, near misses, safe traffic, ego rear-end collisions; seeds far from anything
//! training uses): recall of collisions alerted ≥ 1 s and ≥ 3 s ahead, false alerts per hour on
//! safe driving, near misses alerted, fault accuracy — for the MLCP alone, for the model by its
//! card's alert policy (what `scan` runs by default), and for the TTC rule
//! baseline (alert when the constant-velocity boxes would touch within 2.5 s) — on the set as
//! simulated (straight road), rotated and moved to map offsets up to 10⁷ m, bent onto a
//! 1000 m curve, and as a tracker would deliver it (noisy: Gaussian noise 0.08 m / 0.15 m/s /
//! 0.01 rad on the other actors, 2 % of object messages lost, accelerations differenced;
//! `mlcp_features::condition::noise`).
//!
//! ```text
//! cargo run --release --example scan_eval -- [--per-kind 25] [--safe 100] [--seed 90000000]
//!     [--model FILE | --fit-scenarios N] [--out reports/scan_eval]
//! ```
//! The model is `--model`, else the bundled default. `--fit-scenarios N` instead fits a forest
//! on windows of N scenarios per kind drawn from seeds 1,000,000+ (disjoint from the test seeds):
//! label 1 for windows ending X (and X + 0.2, X + 0.4) s before a collision, label 0 for windows
//! of near misses and safe traffic — a stand-in when no trained model is at hand, reported as such.
//! Writes `eval.md` and `eval.json` to `--out` and prints the table.

use anyhow::Context;
use mlcp_fault::FaultConfig;
use mlcp_features::condition::noise::{degrade, TrackerNoise};
use mlcp_features::{frame_window, FeatureSpec};
use mlcp_frame::TrajectoryFrame;
use mlcp_model::{ForestParams, Mlcp, ModelCard, ModelSource};
use mlcp_scan::evaluate::{evaluate, render_markdown, KnownTruth};
use mlcp_scan::{MlcpScorer, Policy, ScanSettings, TtcRule, WindowScorer};
use mlcp_sim::scenario::{simulate_scenario, ScenarioKind, ScenarioLog};
use mlcp_sim::{bend_frame, rigid_frame};
use mlcp_train::fit_forest;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use rayon::prelude::*;
use std::path::PathBuf;

struct Opts {
    per_kind: u64,
    safe: u64,
    seed: u64,
    model: ModelSource,
    fit_scenarios: Option<u64>,
    out: PathBuf,
}

fn parse() -> anyhow::Result<Opts> {
    let mut o = Opts {
        per_kind: 25,
        safe: 100,
        seed: 90_000_000,
        model: ModelSource::resolve(None),
        fit_scenarios: None,
        out: PathBuf::from("reports/scan_eval"),
    };
    let mut args = std::env::args().skip(1);
    while let Some(flag) = args.next() {
        let mut value = || args.next().with_context(|| format!("{flag} needs a value"));
        match flag.as_str() {
            "--per-kind" => o.per_kind = value()?.parse().context("--per-kind")?,
            "--safe" => o.safe = value()?.parse().context("--safe")?,
            "--seed" => o.seed = value()?.parse().context("--seed")?,
            "--model" => o.model = ModelSource::File(PathBuf::from(value()?)),
            "--out" => o.out = PathBuf::from(value()?),
            "--fit-scenarios" => {
                o.fit_scenarios = Some(value()?.parse().context("--fit-scenarios")?)
            }
            other => anyhow::bail!("unknown flag {other} (see the example's docs)"),
        }
    }
    Ok(o)
}

fn truth(log: &ScenarioLog) -> KnownTruth {
    let t = &log.truth;
    let kind = match t.kind {
        ScenarioKind::SafeTraffic => "safe".to_string(),
        k => k.name().to_string(),
    };
    KnownTruth {
        kind,
        collision: match (t.collision_ids, t.collision_t) {
            (Some((a, b)), Some(tc)) => Some((a, b, tc)),
            _ => None,
        },
        at_fault_id: t.at_fault_id,
    }
}

/// The versions of the held-out set every scorer is evaluated on.
const VERSIONS: [&str; 4] = ["straight", "rotated", "curved", "noisy"];

fn describe(version: &str) -> &'static str {
    match version {
        "rotated" => "rotated (random heading, map offsets up to 10⁷ m)",
        "curved" => "curved (R = 1000 m, left and right in turn)",
        "noisy" => "noisy (tracker noise on the other actors, 2 % of object messages lost)",
        _ => "straight (as simulated)",
    }
}

/// Log `i` of the set in `version`: as simulated, moved rigidly (a heading and a UTM-like
/// offset drawn from `i`), or bent onto a 1000 m curve (left for even `i`, right for odd).
fn transformed(frame: &TrajectoryFrame, version: &str, i: u64) -> anyhow::Result<TrajectoryFrame> {
    match version {
        "curved" => Ok(bend_frame(frame, if i % 2 == 0 { 1e-3 } else { -1e-3 })?),
        "noisy" => Ok(degrade(frame, &TrackerNoise::default(), i)?),
        "rotated" => {
            let mut rng = StdRng::seed_from_u64(i);
            let theta = rng.gen_range(-std::f64::consts::PI..std::f64::consts::PI);
            let (ox, oy) = (rng.gen_range(-1e7..1e7), rng.gen_range(-1e7..1e7));
            Ok(rigid_frame(frame, theta, ox, oy)?)
        }
        _ => Ok(frame.clone()),
    }
}

/// Seeds of the stand-in model's training scenarios (the evaluation uses `--seed`, default 90M).
const FIT_SEED: u64 = 1_000_000;

fn fit_on_scenarios(n: u64) -> anyhow::Result<Mlcp> {
    let spec = FeatureSpec::default();
    let nf = spec.n_features();
    let (mut x, mut y) = (Vec::new(), Vec::new());
    let mut row = vec![0.0; nf];
    let mut push = |log: &ScenarioLog, t: f64, label: u8| {
        if frame_window(&spec, &log.frame, 0, 1, t, &mut row).is_ok() {
            x.extend_from_slice(&row);
            y.push(label);
        }
    };
    for s in FIT_SEED..FIT_SEED + n {
        let mut t_ref = 8.0;
        for kind in [ScenarioKind::CutInCollision, ScenarioKind::EgoRearEnd] {
            let c = simulate_scenario(kind, s);
            if let Some(tc) = c.truth.collision_t {
                t_ref = tc;
                for d in [0.0, 0.2, 0.4] {
                    push(&c, tc - spec.lead_s - d, 1);
                }
            }
        }
        let m = simulate_scenario(ScenarioKind::NearMiss, s);
        for t in [t_ref - spec.lead_s, 4.0, 8.0, 12.0] {
            push(&m, t, 0);
        }
        let f = simulate_scenario(ScenarioKind::SafeTraffic, s);
        for t in [3.0, 6.0, 9.0, 12.0, 14.0] {
            push(&f, t, 0);
        }
    }
    let params = ForestParams {
        n_trees: 100,
        max_depth: 12,
        seed: 5,
        ..ForestParams::default()
    };
    let forest = fit_forest(&x, &y, nf, &params)?;
    let card = ModelCard {
        name: format!("scan-eval stand-in ({n} scenarios per kind)"),
        ..ModelCard::default()
    };
    Ok(Mlcp::new(spec, forest, 0.5, card)?)
}

fn main() -> anyhow::Result<()> {
    let o = parse()?;
    let mut plan: Vec<(ScenarioKind, u64)> = Vec::new();
    for kind in [
        ScenarioKind::CutInCollision,
        ScenarioKind::NearMiss,
        ScenarioKind::EgoRearEnd,
    ] {
        plan.extend((0..o.per_kind).map(|i| (kind, o.seed + i)));
    }
    plan.extend((0..o.safe).map(|i| (ScenarioKind::SafeTraffic, o.seed + i)));
    let logs: Vec<ScenarioLog> = plan
        .par_iter()
        .map(|&(k, s)| simulate_scenario(k, s))
        .collect();
    let truths: Vec<KnownTruth> = logs.iter().map(truth).collect();
    let (model, model_name) = match o.fit_scenarios {
        Some(n) => (
            fit_on_scenarios(n)?,
            format!("forest fitted on {n} scenarios per kind (seeds 1000000+)"),
        ),
        None => (
            o.model
                .load()
                .with_context(|| format!("loading {} (or pass --fit-scenarios N)", o.model))?
                .model,
            o.model.label(),
        ),
    };
    // What `scan` runs by default besides the model alone: the card's alert policy (for the
    // bundled model, the model or the TTC rule; the model alone without a policy).
    let (policy, _) = Policy::Stored
        .scorer(model.clone(), None, None)
        .map_err(anyhow::Error::msg)?;
    let mlcp = MlcpScorer::new(model);
    let ttc = TtcRule::default();
    let (settings, fault) = (ScanSettings::default(), FaultConfig::default());
    let scorers: [&dyn WindowScorer; 3] = [&mlcp, policy.as_ref(), &ttc];
    let mut md = format!(
        "Fresh scenarios: {} per collision/near-miss kind, {} safe (seeds from {}), model {}\n",
        o.per_kind, o.safe, o.seed, model_name,
    );
    let mut all = Vec::new();
    for version in VERSIONS {
        let frames: Vec<TrajectoryFrame> = logs
            .par_iter()
            .enumerate()
            .map(|(i, l)| transformed(&l.frame, version, i as u64))
            .collect::<anyhow::Result<_>>()?;
        let items: Vec<(&TrajectoryFrame, &KnownTruth)> =
            frames.iter().zip(truths.iter()).collect();
        let mut reports = Vec::new();
        for s in scorers {
            reports.push(evaluate(&items, s, &settings, &fault)?);
        }
        md.push_str(&format!(
            "\n### {}\n\n{}",
            describe(version),
            render_markdown(&reports)
        ));
        all.push(serde_json::json!({ "version": version, "reports": reports }));
    }
    let reports = all;
    std::fs::create_dir_all(&o.out)?;
    std::fs::write(o.out.join("eval.md"), &md)?;
    std::fs::write(
        o.out.join("eval.json"),
        serde_json::to_string_pretty(&reports)?,
    )?;
    print!("{md}");
    Ok(())
}
