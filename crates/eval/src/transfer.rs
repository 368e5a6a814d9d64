//! The transfer experiment: a model trained on the bundled simulator, scored with the library's
//! own scan path ([`mlcp_scan::evaluate::evaluate`], i.e. [`mlcp_scan::scan_frame`]) on an
//! external corpus with known truth, beside the time-to-collision rule. Per family: collisions
//! alerted ≥ 1 s and ≥ 3 s ahead; near misses alerted; false alerts per hour on ordinary
//! traffic; and a sweep of the alert threshold (MLCP) and horizon (TTC rule) for the curve of
//! recall ≥ 1 s against near misses alerted.

use crate::corpus::CorpusLog;
use mlcp_fault::FaultConfig;
use mlcp_scan::evaluate::{evaluate, EvalReport, KnownTruth};
use mlcp_scan::{ScanError, ScanSettings, TtcRule, WindowScorer};
use serde::Serialize;

/// One scorer's counts on one family of logs (or on all of them: family `all`).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct FamilyRow {
    pub family: String,
    pub collisions: usize,
    /// Truth collisions the scan also found (within 0.2 s of the truth's contact time).
    pub detected: usize,
    pub alerted_1s: usize,
    pub alerted_3s: usize,
    pub recall_1s: f64,
    pub recall_3s: f64,
    pub near_misses: usize,
    pub near_misses_alerted: usize,
    /// The alerted near misses by grade ([`mlcp_scan::grade`]): an alert there marked a serious
    /// conflict (within 1.5 s of contact or 0.5 m), or none did.
    pub near_misses_alerted_serious: usize,
    pub near_misses_alerted_no_conflict: usize,
}

impl FamilyRow {
    fn add(&mut self, r: &EvalReport) {
        self.collisions += r.n_collisions;
        self.detected += r.n_detected;
        self.alerted_1s += r.alerted_1s;
        self.alerted_3s += r.alerted_3s;
        self.near_misses += r.near_miss_logs;
        self.near_misses_alerted += r.near_miss_logs_alerted;
        self.near_misses_alerted_serious += r.near_miss_logs_alerted_serious;
        self.near_misses_alerted_no_conflict += r.near_miss_logs_alerted_no_conflict;
        self.recall_1s = ratio(self.alerted_1s, self.collisions);
        self.recall_3s = ratio(self.alerted_3s, self.collisions);
    }
    /// Share of near misses alerted (NaN without near misses).
    pub fn near_miss_rate(&self) -> f64 {
        ratio(self.near_misses_alerted, self.near_misses)
    }
}

fn ratio(a: usize, b: usize) -> f64 {
    if b == 0 {
        f64::NAN
    } else {
        a as f64 / b as f64
    }
}

/// One scorer at one threshold over the corpus.
#[derive(Clone, Debug, Serialize)]
pub struct ScorerResult {
    pub scorer: String,
    /// The MLCP's alert threshold or the TTC rule's horizon (s).
    pub threshold: f64,
    /// Per family (collisions and near misses of that family), then `all`.
    pub families: Vec<FamilyRow>,
    pub ordinary_logs: usize,
    pub ordinary_hours: f64,
    pub ordinary_alerts: usize,
    pub false_alerts_per_hour: f64,
    /// Corpus indices of the logs whose truth collision was alerted ≥ 1 s ahead (ascending).
    pub alerted_1s_logs: Vec<usize>,
}

impl ScorerResult {
    /// The row over every family.
    pub fn all(&self) -> &FamilyRow {
        self.families
            .last()
            .expect("the `all` row is always present")
    }
}

/// Which scorer a curve point belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum CurveScorer {
    Mlcp,
    Ttc,
}

/// One point of the threshold sweep.
#[derive(Clone, Debug, Serialize)]
pub struct CurvePoint {
    pub scorer: CurveScorer,
    pub threshold: f64,
    pub recall_1s: f64,
    pub recall_3s: f64,
    pub near_misses_alerted: usize,
    pub near_misses: usize,
    pub false_alerts_per_hour: f64,
}

/// The whole experiment.
#[derive(Clone, Debug, Serialize)]
pub struct Transfer {
    pub part: String,
    pub format: String,
    pub n_logs: usize,
    pub model: String,
    /// The MLCP at its stored threshold, then the TTC rule at its default horizon.
    pub side_by_side: Vec<ScorerResult>,
    pub curve: Vec<CurvePoint>,
    /// The best MLCP recall ≥ 1 s on the curve at or below the default TTC rule's near-miss
    /// rate, and that rule's recall (the dominance target compares the two).
    pub mlcp_recall_at_ttc_near_miss_rate: f64,
    pub ttc_recall_1s: f64,
    /// The side-by-side MLCP and TTC rule on the same collisions (`None` without collisions).
    pub paired: Option<Paired>,
}

/// The collision families in report order; anything else found in the corpus follows.
pub const FAMILIES: [&str; 4] = ["cut_in", "cut_in_brake", "pushed_cut_in", "ego_rear_end"];

fn families(logs: &[CorpusLog]) -> Vec<String> {
    let mut out: Vec<String> = FAMILIES.iter().map(|s| s.to_string()).collect();
    for l in logs {
        if l.truth.kind != "ordinary" && !out.contains(&l.truth.family) {
            out.push(l.truth.family.clone());
        }
    }
    out.retain(|f| logs.iter().any(|l| &l.truth.family == f));
    out
}

/// Scans the corpus once with `scorer` (threshold override in `settings`) and counts per family.
pub fn score(
    logs: &[CorpusLog],
    truths: &[KnownTruth],
    scorer: &dyn WindowScorer,
    threshold: f64,
    settings: &ScanSettings,
    fault: &FaultConfig,
) -> Result<ScorerResult, ScanError> {
    let mut all = FamilyRow {
        family: "all".into(),
        ..Default::default()
    };
    let mut rows = Vec::new();
    let mut alerted_1s_logs = Vec::new();
    let mut group = |keep: &dyn Fn(&CorpusLog) -> bool| -> Result<EvalReport, ScanError> {
        let (index, picked): (Vec<usize>, Vec<_>) = logs
            .iter()
            .zip(truths)
            .enumerate()
            .filter(|(_, (l, _))| keep(l))
            .map(|(i, (l, t))| (i, (&l.frame, t)))
            .unzip();
        let r = evaluate(&picked, scorer, settings, fault)?;
        // `collisions_alerted_1s` follows the picked logs that have a truth collision.
        let with_collision = index.iter().filter(|&&i| truths[i].collision.is_some());
        for (&i, &hit) in with_collision.zip(&r.collisions_alerted_1s) {
            if hit {
                alerted_1s_logs.push(i);
            }
        }
        Ok(r)
    };
    for fam in families(logs) {
        let r = group(&|l: &CorpusLog| l.truth.family == fam && l.truth.kind != "ordinary")?;
        let mut row = FamilyRow {
            family: fam,
            ..Default::default()
        };
        row.add(&r);
        all.add(&r);
        rows.push(row);
    }
    // A corpus of ordinary traffic only has no collision to recall (NaN, shown as `–`, not 0).
    all.recall_1s = ratio(all.alerted_1s, all.collisions);
    all.recall_3s = ratio(all.alerted_3s, all.collisions);
    rows.push(all);
    let ord = group(&|l: &CorpusLog| l.truth.kind == "ordinary")?;
    alerted_1s_logs.sort_unstable();
    Ok(ScorerResult {
        scorer: scorer.name(),
        threshold,
        families: rows,
        ordinary_logs: ord.n_logs,
        ordinary_hours: ord.safe_hours,
        ordinary_alerts: ord.safe_alerts,
        false_alerts_per_hour: ord.false_alerts_per_hour,
        alerted_1s_logs,
    })
}

/// The MLCP against the TTC rule on the same collisions (alerted ≥ 1 s ahead or not), with the
/// exact two-sided McNemar test of "neither scorer alerts more often": of the collisions only
/// one of the two alerts, how many each.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Paired {
    pub collisions: usize,
    pub both: usize,
    pub mlcp_only: usize,
    pub ttc_only: usize,
    pub neither: usize,
    /// Two-sided exact binomial p of the discordant split (1 when there is none).
    pub p_value: f64,
}

impl Paired {
    pub fn new(collisions: usize, mlcp: &[usize], ttc: &[usize]) -> Paired {
        let both = mlcp.iter().filter(|i| ttc.contains(i)).count();
        let (mlcp_only, ttc_only) = (mlcp.len() - both, ttc.len() - both);
        Paired {
            collisions,
            both,
            mlcp_only,
            ttc_only,
            neither: collisions - both - mlcp_only - ttc_only,
            p_value: mcnemar_exact(mlcp_only as u64, ttc_only as u64),
        }
    }
}

/// Two-sided exact McNemar p for `b` and `c` discordant pairs: 2 · P(X ≤ min(b, c)) for
/// X ~ Binomial(b + c, 1/2), capped at 1.
pub fn mcnemar_exact(b: u64, c: u64) -> f64 {
    let n = b + c;
    if n == 0 {
        return 1.0;
    }
    let k = b.min(c);
    // ln C(n, i) − n ln 2, summed in linear space (n is small: the corpus's collisions).
    let ln_half_n = n as f64 * std::f64::consts::LN_2;
    let ln_fact = |m: u64| mlcp_report::stats::ln_gamma(m as f64 + 1.0);
    let tail: f64 = (0..=k)
        .map(|i| (ln_fact(n) - ln_fact(i) - ln_fact(n - i) - ln_half_n).exp())
        .sum();
    (2.0 * tail).min(1.0)
}

/// The sweep: MLCP alert thresholds and TTC horizons (s).
#[derive(Clone, Debug)]
pub struct Sweep {
    pub mlcp_thresholds: Vec<f64>,
    pub ttc_horizons_s: Vec<f64>,
    /// The TTC rule's horizon for the side-by-side table (`scan --ttc`'s usual 2.5 s).
    pub ttc_default_s: f64,
    /// The TTC rule's lateral extrapolation limit ([`TtcRule::lateral_s`]; `--ttc-lateral`).
    pub ttc_lateral_s: Option<f64>,
    /// [`ScanSettings::start_substeps`] for every scorer (`--start-substeps`).
    pub start_substeps: u32,
    /// [`TtcRule::accel`] (`--ttc-accel`).
    pub ttc_accel: bool,
}

impl Default for Sweep {
    fn default() -> Self {
        Sweep {
            mlcp_thresholds: (1..=19).map(|k| f64::from(k) / 20.0).collect(),
            ttc_horizons_s: (2..=24).map(|k| f64::from(k) / 4.0).collect(),
            ttc_default_s: 2.5,
            ttc_lateral_s: None,
            start_substeps: ScanSettings::default().start_substeps,
            ttc_accel: false,
        }
    }
}

fn point(scorer: CurveScorer, r: &ScorerResult) -> CurvePoint {
    let a = r.all();
    CurvePoint {
        scorer,
        threshold: r.threshold,
        recall_1s: a.recall_1s,
        recall_3s: a.recall_3s,
        near_misses_alerted: a.near_misses_alerted,
        near_misses: a.near_misses,
        false_alerts_per_hour: r.false_alerts_per_hour,
    }
}

/// The alert threshold chosen on `logs` (meant for the validation part): among `sweep`'s MLCP
/// thresholds, the one with the best recall ≥ 1 s whose near-miss alert rate is at most the
/// default TTC rule's (ties: the higher threshold); the highest threshold when none is.
pub fn choose_threshold(
    logs: &[CorpusLog],
    mlcp: &dyn WindowScorer,
    sweep: &Sweep,
    fault: &FaultConfig,
) -> Result<f64, ScanError> {
    let truths: Vec<KnownTruth> = logs.iter().map(|l| l.truth.known()).collect();
    let base = ScanSettings {
        parallel_pairs: false,
        start_substeps: sweep.start_substeps,
        ..Default::default()
    };
    let ttc = TtcRule {
        ttc_s: sweep.ttc_default_s,
        lateral_s: sweep.ttc_lateral_s,
        accel: sweep.ttc_accel,
        ..TtcRule::default()
    };
    let rate = score(logs, &truths, &ttc, sweep.ttc_default_s, &base, fault)?
        .all()
        .near_miss_rate();
    let mut best: Option<(f64, f64)> = None;
    for &th in &sweep.mlcp_thresholds {
        let s = ScanSettings {
            threshold: Some(th),
            ..base.clone()
        };
        let a = score(logs, &truths, mlcp, th, &s, fault)?.all().clone();
        // Without near misses in the part (NaN rates), every threshold is admissible.
        let (r, cap) = (a.near_miss_rate(), rate + 1e-12);
        let ok = r.is_nan() || cap.is_nan() || r <= cap;
        let recall = if a.recall_1s.is_nan() {
            0.0
        } else {
            a.recall_1s
        };
        if ok && best.is_none_or(|(r, _)| recall >= r) {
            best = Some((recall, th));
        }
    }
    let top = sweep.mlcp_thresholds.iter().copied().fold(0.0, f64::max);
    Ok(best.map_or(top, |(_, th)| th))
}

/// What the experiment is run on, for the report.
pub struct Labels<'a> {
    pub part: &'a str,
    pub format: &'a str,
    pub model: &'a str,
}

/// Runs the experiment: `mlcp` at `mlcp_threshold` (its stored one) and the TTC rule side by
/// side (then, for a union, the union's model alone at its threshold and the union's TTC rule
/// alone), then the sweep. Logs are scanned in parallel, their pairs sequentially.
pub fn run(
    logs: &[CorpusLog],
    mlcp: &dyn WindowScorer,
    mlcp_threshold: f64,
    sweep: &Sweep,
    labels: &Labels,
    fault: &FaultConfig,
) -> Result<Transfer, ScanError> {
    let truths: Vec<KnownTruth> = logs.iter().map(|l| l.truth.known()).collect();
    let base = ScanSettings {
        parallel_pairs: false,
        start_substeps: sweep.start_substeps,
        ..Default::default()
    };
    let at = |t: Option<f64>| ScanSettings {
        threshold: t,
        ..base.clone()
    };
    let ttc = |h: f64| TtcRule {
        ttc_s: h,
        lateral_s: sweep.ttc_lateral_s,
        accel: sweep.ttc_accel,
        ..TtcRule::default()
    };
    let m = score(
        logs,
        &truths,
        mlcp,
        mlcp_threshold,
        &at(Some(mlcp_threshold)),
        fault,
    )?;
    let t = score(
        logs,
        &truths,
        &ttc(sweep.ttc_default_s),
        sweep.ttc_default_s,
        &base,
        fault,
    )?;
    let mut curve = Vec::new();
    for &th in &sweep.mlcp_thresholds {
        let r = score(logs, &truths, mlcp, th, &at(Some(th)), fault)?;
        curve.push(point(CurveScorer::Mlcp, &r));
    }
    for &h in &sweep.ttc_horizons_s {
        let r = score(logs, &truths, &ttc(h), h, &base, fault)?;
        curve.push(point(CurveScorer::Ttc, &r));
    }
    let ttc_rate = t.all().near_miss_rate();
    let best = curve
        .iter()
        .chain(std::iter::once(&point(CurveScorer::Mlcp, &m)))
        .filter(|p| p.scorer == CurveScorer::Mlcp)
        .filter(|p| ratio(p.near_misses_alerted, p.near_misses) <= ttc_rate + 1e-12)
        .map(|p| p.recall_1s)
        .fold(f64::NAN, f64::max);
    let n_collisions = m.all().collisions;
    let paired = (n_collisions > 0)
        .then(|| Paired::new(n_collisions, &m.alerted_1s_logs, &t.alerted_1s_logs));
    let ttc_recall_1s = t.all().recall_1s;
    let mut side_by_side = vec![m, t];
    // A union's parts alone beside it: the model at the union's threshold, and the union's own
    // TTC rule (its horizon, lateral cap and extrapolation).
    if let Some((model, th, rule)) = mlcp.union_parts() {
        side_by_side.push(score(logs, &truths, model, th, &at(Some(th)), fault)?);
        side_by_side.push(score(logs, &truths, &rule, rule.ttc_s, &base, fault)?);
    }
    Ok(Transfer {
        paired,
        part: labels.part.into(),
        format: labels.format.into(),
        n_logs: logs.len(),
        model: labels.model.into(),
        mlcp_recall_at_ttc_near_miss_rate: best,
        ttc_recall_1s,
        side_by_side,
        curve,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::corpus::TruthRow;
    use mlcp_testkit::scripted::cut_in_and_ordinary;
    use std::path::PathBuf;

    fn log(
        family: &str,
        kind: &str,
        frame: mlcp_frame::TrajectoryFrame,
        c: Option<(u64, u64, f64)>,
    ) -> CorpusLog {
        CorpusLog {
            path: PathBuf::from(format!("{family}_{kind}.csv")),
            truth: TruthRow {
                log: String::new(),
                mcap: String::new(),
                split: "reported".into(),
                family: family.into(),
                kind: kind.into(),
                ego_id: 0,
                collision: c,
                lane_changer_id: None,
                min_gap_m: None,
            },
            frame,
        }
    }

    /// A corpus of ordinary traffic only (validation/sumo-ordinary): false alerts are counted,
    /// and recall is undefined (NaN, shown as `–`), never a recall of 0.
    #[test]
    fn an_ordinary_only_corpus_has_no_recall_but_counts_false_alerts() {
        let (_, safe) = cut_in_and_ordinary();
        let logs = vec![log("ordinary", "ordinary", safe, None)];
        let sweep = Sweep {
            mlcp_thresholds: vec![0.5],
            ttc_horizons_s: vec![2.5],
            ttc_default_s: 2.5,
            ttc_lateral_s: None,
            start_substeps: ScanSettings::default().start_substeps,
            ttc_accel: false,
        };
        let labels = Labels {
            part: "validation",
            format: "csv",
            model: "ttc",
        };
        let r = run(
            &logs,
            &TtcRule::default(),
            0.5,
            &sweep,
            &labels,
            &FaultConfig::default(),
        )
        .unwrap();
        for side in &r.side_by_side {
            assert_eq!(side.families.len(), 1, "only `all`");
            assert!(side.all().recall_1s.is_nan() && side.all().recall_3s.is_nan());
            assert_eq!(side.ordinary_logs, 1);
            assert!(side.false_alerts_per_hour.is_finite());
        }
        assert!(r.curve.iter().all(|p| p.recall_1s.is_nan()));
    }

    /// A cut-in collision the TTC rule alerts ≥ 1 s ahead, a near miss that passes 2 m to the
    /// side, and ordinary traffic: counts land in the right family and in `all`.
    #[test]
    fn counts_per_family_and_sweeps_both_scorers() {
        let (cut, safe) = cut_in_and_ordinary();
        let logs = vec![
            log("cut_in", "collision", cut, Some((0, 1, 5.17))),
            log("ordinary", "ordinary", safe, None),
        ];
        let sweep = Sweep {
            mlcp_thresholds: vec![0.5],
            ttc_horizons_s: vec![0.5, 2.5],
            ttc_default_s: 2.5,
            ttc_lateral_s: None,
            start_substeps: ScanSettings::default().start_substeps,
            ttc_accel: false,
        };
        let labels = Labels {
            part: "reported",
            format: "csv",
            model: "ttc",
        };
        let scorer = TtcRule::default();
        let r = run(
            &logs,
            &scorer,
            0.5,
            &sweep,
            &labels,
            &FaultConfig::default(),
        )
        .unwrap();
        let t = &r.side_by_side[1];
        assert_eq!(t.families.len(), 2, "cut_in and all");
        assert_eq!(
            (t.families[0].family.as_str(), t.families[0].collisions),
            ("cut_in", 1)
        );
        assert_eq!(t.all().alerted_1s, 1);
        assert_eq!(t.ordinary_logs, 1);
        assert!((t.ordinary_hours - 0.1).abs() < 1e-9);
        assert_eq!(t.false_alerts_per_hour, 0.0);
        assert_eq!(r.curve.len(), 3);
        // A 0.5 s horizon cannot alert 1 s ahead.
        assert_eq!(r.curve[1].recall_1s, 0.0);
        assert_eq!(r.curve[2].recall_1s, 1.0);
        assert_eq!(r.ttc_recall_1s, 1.0);
        // The same rule on both sides: the collision is alerted by both.
        assert_eq!(t.alerted_1s_logs, vec![0]);
        let p = r.paired.unwrap();
        assert_eq!(
            (p.collisions, p.both, p.mlcp_only, p.ttc_only, p.neither),
            (1, 1, 0, 0, 0)
        );
        assert_eq!(p.p_value, 1.0);
    }

    #[test]
    fn paired_counts_and_the_exact_mcnemar_p() {
        let p = Paired::new(6, &[0, 2, 3, 5], &[0, 1, 3]);
        assert_eq!((p.both, p.mlcp_only, p.ttc_only, p.neither), (2, 2, 1, 1));
        // 2 · P(X ≤ 1), X ~ Bin(3, 1/2) = 2 · 4/8.
        assert!((p.p_value - 1.0).abs() < 1e-12);
        assert!((mcnemar_exact(3, 0) - 0.25).abs() < 1e-12);
        assert!((mcnemar_exact(0, 7) - 2.0 / 128.0).abs() < 1e-12);
        // 2 · (1 + 12 + 66) / 4096.
        assert!((mcnemar_exact(10, 2) - 158.0 / 4096.0).abs() < 1e-12);
        assert_eq!(mcnemar_exact(0, 0), 1.0);
        assert_eq!(mcnemar_exact(4, 4), 1.0);
    }
}
