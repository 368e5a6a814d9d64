//! Scores a model (alone and by its card's alert policy) and the TTC rule on fresh logs of every scripted training family
//! (`mlcp_sim::families`), family by family: collisions alerted ≥ 1 s and ≥ 3 s ahead
//! with the mean lead and fault accuracy, near misses alerted, and false alerts per hour on the
//! families that neither collide nor nearly do (close passes, ordinary and dense traffic,
//! lateral motion at a safe distance). Logs are drawn from the default behaviour space (with
//! background traffic on half of them, as in the recipe) from seeds 5,000,000,000 + 10,000 ×
//! family + i, disjoint from every seed `generate` uses (3,000,000,000 + less than 10⁹). A
//! family the model was not trained on (e.g. `several_adversaries` for a model whose data had
//! `behaviour.several_scale = 0`) shows how far it carries beyond its behaviour space.
//!
//! ```text
//! cargo run --release --example family_eval -- [--per-family 40] [--model FILE] [--out reports/family_eval]
//! ```
//! Writes `eval.md` and `eval.json` to `--out` and prints the table.

use anyhow::Context;
use mlcp_fault::FaultConfig;
use mlcp_frame::TrajectoryFrame;
use mlcp_model::ModelSource;
use mlcp_scan::evaluate::{evaluate, EvalReport, KnownTruth};
use mlcp_scan::{MlcpScorer, Policy, ScanSettings, TtcRule, WindowScorer};
use mlcp_sim::families::{simulate_family, Family, FamilyLog};
use mlcp_sim::BehaviourSpace;
use rayon::prelude::*;
use std::fmt::Write as _;
use std::path::PathBuf;

const SEED_BASE: u64 = 5_000_000_000;

struct Opts {
    per_family: u64,
    model: ModelSource,
    out: PathBuf,
}

fn parse() -> anyhow::Result<Opts> {
    let mut o = Opts {
        per_family: 40,
        model: ModelSource::resolve(None),
        out: PathBuf::from("reports/family_eval"),
    };
    let mut args = std::env::args().skip(1);
    while let Some(flag) = args.next() {
        let mut value = || args.next().with_context(|| format!("{flag} needs a value"));
        match flag.as_str() {
            "--per-family" => o.per_family = value()?.parse().context("--per-family")?,
            "--model" => o.model = ModelSource::resolve(Some(&PathBuf::from(value()?))),
            "--out" => o.out = PathBuf::from(value()?),
            other => {
                anyhow::bail!("unknown flag {other} (--per-family N, --model FILE, --out DIR)")
            }
        }
    }
    anyhow::ensure!(o.per_family > 0, "--per-family must be at least 1");
    Ok(o)
}

/// The truth of a family log: collisions are the ego's with the adversary (actor 1), whose lane
/// change is at fault, except an ego rear-end's (the ego's).
fn truth(log: &FamilyLog) -> KnownTruth {
    let f = log.family;
    let kind = if f.collides() {
        f.name().to_string()
    } else if matches!(
        f,
        Family::NearMissCutIn | Family::NearMissRearEnd | Family::NearMissSeveral
    ) {
        "near_miss".to_string()
    } else {
        "safe".to_string()
    };
    KnownTruth {
        kind,
        collision: log.collision_t.map(|t| (0, 1, t)),
        at_fault_id: log.collision_t.map(|_| u64::from(f != Family::EgoRearEnd)),
    }
}

fn num(x: f64, digits: usize) -> String {
    if x.is_finite() {
        format!("{x:.digits$}")
    } else {
        "–".into()
    }
}

/// One scorer's cell for one family: what the family is there to show.
fn cell(r: &EvalReport) -> String {
    if r.n_collisions > 0 {
        format!(
            "{} / {} ({}/{}), lead {} s, fault {}",
            num(r.recall_1s, 3),
            num(r.recall_3s, 3),
            r.alerted_1s,
            r.n_collisions,
            num(r.mean_lead_s, 2),
            num(r.fault_accuracy, 2)
        )
    } else if r.near_miss_logs > 0 {
        format!(
            "{}/{} near misses alerted",
            r.near_miss_logs_alerted, r.near_miss_logs
        )
    } else {
        format!(
            "{} alert{} in {} h ({} / h)",
            r.safe_alerts,
            if r.safe_alerts == 1 { "" } else { "s" },
            num(r.safe_hours, 3),
            num(r.false_alerts_per_hour, 1)
        )
    }
}

fn main() -> anyhow::Result<()> {
    let o = parse()?;
    let space = BehaviourSpace::default();
    let plan: Vec<(Family, u64)> = Family::ALL
        .iter()
        .enumerate()
        .flat_map(|(f, &fam)| {
            (0..o.per_family).map(move |i| (fam, SEED_BASE + f as u64 * 10_000 + i))
        })
        .collect();
    let logs: Vec<FamilyLog> = plan
        .par_iter()
        .filter_map(|&(f, s)| simulate_family(f, s, &space))
        .collect();
    let model = o
        .model
        .load()
        .with_context(|| format!("loading {}", o.model))?
        .model;
    // What `scan` runs by default: the card's alert policy (the model alone without one).
    let (policy, _) = Policy::Stored
        .scorer(model.clone(), None, None)
        .map_err(anyhow::Error::msg)?;
    let mlcp = MlcpScorer::new(model);
    let ttc = TtcRule::default();
    let (settings, fault) = (ScanSettings::default(), FaultConfig::default());
    let scorers: [&dyn WindowScorer; 3] = [&mlcp, policy.as_ref(), &ttc];
    let mut md = format!(
        "Fresh family logs: up to {} per family (seeds from {SEED_BASE}; {} logs drawn), \
         model {} alone and by its card's alert policy, the TTC rule at {} s; scan settings \
         as `scan`'s defaults (alert starts refined every {} s).\n\nCollision families: \
         recall >= 1 s / >= 3 s (alerted >= 1 s / collisions), mean lead of the alerted, fault \
         accuracy. Near misses: logs alerted. The other families: false alerts per hour.\n\n\
         | family | logs | {} | {} | {} |\n|---|---|---|---|---|\n",
        o.per_family,
        logs.len(),
        o.model.label(),
        ttc.ttc_s,
        ttc.timing().step_s / f64::from(settings.start_substeps),
        scorers[0].name(),
        scorers[1].name(),
        scorers[2].name(),
    );
    let mut json = Vec::new();
    for fam in Family::ALL {
        let picked: Vec<(&TrajectoryFrame, KnownTruth)> = logs
            .iter()
            .filter(|l| l.family == fam)
            .map(|l| (&l.frame, truth(l)))
            .collect();
        if picked.is_empty() {
            continue;
        }
        let items: Vec<(&TrajectoryFrame, &KnownTruth)> =
            picked.iter().map(|(f, t)| (*f, t)).collect();
        let reports = scorers
            .iter()
            .map(|s| evaluate(&items, *s, &settings, &fault))
            .collect::<Result<Vec<_>, _>>()?;
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} |",
            fam.name(),
            items.len(),
            cell(&reports[0]),
            cell(&reports[1]),
            cell(&reports[2])
        );
        json.push(serde_json::json!({ "family": fam.name(), "reports": reports }));
    }
    std::fs::create_dir_all(&o.out)?;
    std::fs::write(o.out.join("eval.md"), &md)?;
    std::fs::write(
        o.out.join("eval.json"),
        serde_json::to_string_pretty(&json)?,
    )?;
    print!("{md}");
    Ok(())
}
