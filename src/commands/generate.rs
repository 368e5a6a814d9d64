//! `mlcp-audit generate`: MLCP training data from the bundled simulator and the HybridPair CE
//! search, written as the generated-data directory (frames, path table, summary, plots).

use super::{Ctx, Outcome};
use anyhow::Context as _;
use mlcp_ce::baseline::monte_carlo;
use mlcp_ce::cost::{pair_cost, summarize, Archive};
use mlcp_ce::estimate::estimate;
use mlcp_ce::output::{self, BatchSummary, PathRow, RunSummary};
use mlcp_ce::{
    draw_batch, helper_paths, plot, search_pair, Batch, GenerateConfig, PairSample, PathType,
    WorldPlans,
};
use mlcp_frame::TrajectoryFrame;
use mlcp_sim::families::Family;
use mlcp_sim::{bend_frame, rollout, to_frame, Recorder, RolloutResult};
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Arguments of `mlcp-audit generate`.
#[derive(Debug, clap::Args)]
pub struct GenerateArgs {
    /// TOML configuration; every value defaults to the paper's setting (see configs/generate.toml).
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Master seed (overrides `seed` in the config); the same seed gives the same data.
    #[arg(long, value_name = "N")]
    pub seed: Option<u64>,
    /// Output directory (created if missing; generated files in it are replaced).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Number of successful CE batches (one core pair each); replaces `run.batches` and the
    /// paper-sized count targets.
    #[arg(long, value_name = "N")]
    pub batches: Option<usize>,
    /// Also estimate P(collision) of one cut-in encounter from the initial distribution by
    /// importance sampling with the final CE density, next to plain Monte Carlo (estimate.json).
    #[arg(long)]
    pub estimate: bool,
    /// Also add N scripted simulator scenarios of each kind (cut-in collision, near miss, safe
    /// traffic, ego rear-end) and `behaviour.scale` x N of each wide family (cut-in, cut-in
    /// then brake, pushed cut-in, inattentive rear-end, their near misses, close pass, ordinary
    /// traffic) as paths of type `scenario` (not in the paper; see the README's
    /// method section). The bundled model is trained with 60.
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub scenarios: usize,
}

/// Loads the config and applies the command-line overrides.
pub fn settings(args: &GenerateArgs) -> anyhow::Result<GenerateConfig> {
    let mut cfg = match &args.config {
        Some(p) => GenerateConfig::from_file(p)?,
        None => GenerateConfig::default(),
    };
    if let Some(s) = args.seed {
        cfg.seed = s;
    }
    if let Some(n) = args.batches {
        cfg.run.batches = n;
        cfg.run.target_positive = 0;
        cfg.run.target_negative = 0;
        cfg.run.max_batches = 2 * n + 2;
    }
    cfg.validate()?;
    Ok(cfg)
}

pub fn run(ctx: &Ctx, args: &GenerateArgs) -> anyhow::Result<Outcome> {
    let cfg = settings(args)?;
    let dir = &args.out;
    for sub in ["frames", "plots"] {
        std::fs::create_dir_all(dir.join(sub))
            .with_context(|| format!("cannot create {}", dir.join(sub).display()))?;
    }
    // The exact settings of this run, so that the data say how they were made (`train`'s card
    // names this file in its generation command when it is not the built-in default).
    let used = dir.join(mlcp_ce::CONFIG_FILE);
    std::fs::write(&used, toml::to_string_pretty(&cfg)?)
        .with_context(|| format!("cannot write {}", used.display()))?;
    let mut gen = Generation::new(&cfg, dir);
    gen.flush()?;
    gen.run_batches(ctx)?;
    if cfg.run.monte_carlo_baseline && gen.summary.rollouts_search > 0 {
        ctx.note(format!(
            "plain Monte Carlo baseline with the same budget ({} rollouts)",
            gen.summary.rollouts_search
        ));
        gen.summary.monte_carlo =
            Some(monte_carlo(&cfg, &gen.batches, gen.summary.rollouts_search));
    }
    if args.scenarios > 0 {
        ctx.note(format!(
            "adding {} scripted scenarios of each kind",
            args.scenarios
        ));
        let first_batch = gen.rows.iter().map(|r| r.batch_id + 1).max().unwrap_or(0);
        let rows = mlcp_ce::scenarios::scenario_paths(
            dir,
            args.scenarios,
            cfg.seed,
            gen.rows.len() as u64,
            first_batch,
            &cfg.sim.road.curve,
        )?;
        gen.rows.extend(rows);
        let per_family = cfg.behaviour.paths_of(Family::CutIn, args.scenarios);
        let lateral = cfg.behaviour.paths_of(Family::LateralSafe, args.scenarios);
        ctx.note(format!(
            "adding {per_family} scripted logs of each wide family (behaviour space){}",
            if lateral > 0 {
                format!(", {lateral} of lateral_safe")
            } else {
                String::new()
            }
        ));
        let first_batch = gen.rows.iter().map(|r| r.batch_id + 1).max().unwrap_or(0);
        let rows = mlcp_ce::families::family_paths(
            dir,
            args.scenarios,
            cfg.seed,
            gen.rows.len() as u64,
            first_batch,
            &cfg.behaviour,
            &cfg.sim.road.curve,
        )?;
        gen.rows.extend(rows);
        gen.flush()?;
    }
    gen.plots()?;
    if args.estimate {
        ctx.note("estimating P(collision) by importance sampling");
        let est = estimate(&cfg);
        output::write_json(&dir.join("estimate.json"), &est)?;
        ctx.note(format!(
            "P(collision): IS {:.3e} (95% CI {:.3e}..{:.3e}), plain MC {:.3e} (95% CI {:.3e}..{:.3e})",
            est.p_is, est.ci95_is[0], est.ci95_is[1], est.p_mc, est.ci95_mc[0], est.ci95_mc[1]
        ));
        gen.summary.estimate = Some(est);
    }
    gen.summary.complete = true;
    gen.flush()?;
    let s = &gen.summary;
    ctx.note(format!(
        "{} paths ({} positive, {} negative) from {} pairs in {} batches, {:.1} s, {} rollouts -> {}",
        s.paths, s.positive, s.negative, s.pairs_found, s.batches_attempted, s.wall_time_s,
        s.rollouts_total, dir.display()
    ));
    Ok(Outcome::CLEAN)
}

/// The state of a run: rows so far, summary, archive of pair summaries.
struct Generation<'a> {
    cfg: &'a GenerateConfig,
    dir: &'a Path,
    rows: Vec<PathRow>,
    summary: RunSummary,
    archive: Archive,
    batches: Vec<Batch>,
    first_pair: Option<(TrajectoryFrame, TrajectoryFrame)>,
    start: Instant,
}

/// One path to record: its type, plans, rollout and cost.
struct Pending {
    path_type: PathType,
    plans: WorldPlans,
    result: RolloutResult,
    cost: f64,
}

impl<'a> Generation<'a> {
    fn new(cfg: &'a GenerateConfig, dir: &'a Path) -> Self {
        Generation {
            cfg,
            dir,
            rows: Vec::new(),
            summary: RunSummary {
                seed: cfg.seed,
                integration_step_s: cfg.sim.dt,
                ..Default::default()
            },
            archive: Archive::default(),
            batches: Vec::new(),
            first_pair: None,
            start: Instant::now(),
        }
    }

    fn wanted(&self) -> bool {
        let r = &self.cfg.run;
        (self.summary.pairs_found as usize) < r.batches
            || (self.summary.positive as usize) < r.target_positive
            || (self.summary.negative as usize) < r.target_negative
    }

    fn run_batches(&mut self, ctx: &Ctx) -> anyhow::Result<()> {
        let mut id = 0u64;
        while self.wanted() && (id as usize) < self.cfg.run.max_batches {
            self.one_batch(ctx, id)?;
            id += 1;
        }
        Ok(())
    }

    fn one_batch(&mut self, ctx: &Ctx, id: u64) -> anyhow::Result<()> {
        let t0 = Instant::now();
        let cfg = self.cfg;
        let batch = draw_batch(cfg, id);
        let pb = ctx.progress(cfg.ce.max_iterations as u64, &format!("batch {id}"));
        let out = search_pair(cfg, &batch, &self.archive, |_, g| {
            pb.set_message(format!("batch {id} g={g:.0}"));
            pb.inc(1);
        });
        pb.finish_and_clear();
        let mut bs = BatchSummary {
            batch_id: id,
            side: batch.side.as_str().into(),
            found_pair: out.pair.is_some(),
            iterations: out.iterations,
            gamma: out.gammas.clone(),
            search_rollouts: out.rollouts,
            ..Default::default()
        };
        self.summary.rollouts_search += out.rollouts;
        if let Some(core) = &out.pair {
            let (helpers, hr) = helper_paths(cfg, &batch, core, &out.final_dist);
            bs.helper_rollouts = hr;
            bs.final_cost = Some(core.cost.total);
            self.summary.rollouts_helpers += hr;
            let pending = self.pending(&batch, core, helpers);
            self.record(&batch, core, out.iterations, pending, &mut bs)?;
            self.archive.push(
                summarize(&core.vanilla.adversary, &batch.grid),
                summarize(&core.perturbed.adversary, &batch.grid),
            );
            self.summary.pairs_found += 1;
        }
        bs.wall_time_s = t0.elapsed().as_secs_f64();
        self.summary.batches_attempted += 1;
        self.summary.batches.push(bs);
        self.batches.push(batch);
        self.flush()
    }

    /// Core pair first, then the helpers, each with its cost against the core counterpart.
    fn pending(
        &self,
        batch: &Batch,
        core: &PairSample,
        helpers: Vec<mlcp_ce::HelperPath>,
    ) -> Vec<Pending> {
        let (p, g, a) = (&self.cfg.cost, &batch.grid, &self.archive);
        let mut out = vec![
            Pending {
                path_type: PathType::Vanilla,
                plans: core.vanilla.clone(),
                result: core.rv,
                cost: core.cost.total,
            },
            Pending {
                path_type: PathType::Perturbed,
                plans: core.perturbed.clone(),
                result: core.rp,
                cost: core.cost.total,
            },
        ];
        for h in helpers {
            let cost = match h.path_type {
                PathType::VariantPerturbed => {
                    pair_cost(p, g, &core.vanilla, &h.plans, &core.rv, &h.result, a)
                }
                _ => pair_cost(p, g, &h.plans, &core.perturbed, &h.result, &core.rp, a),
            };
            out.push(Pending {
                path_type: h.path_type,
                plans: h.plans,
                result: h.result,
                cost: cost.total,
            });
        }
        out
    }

    fn record(
        &mut self,
        batch: &Batch,
        core: &PairSample,
        iterations: usize,
        pending: Vec<Pending>,
        bs: &mut BatchSummary,
    ) -> anyhow::Result<()> {
        let cfg = self.cfg;
        let first_id = self.rows.len() as u64;
        let pair_id = self.summary.pairs_found;
        let core_t = core.rp.collision.map(|c| c.t).unwrap_or(cfg.sim.duration);
        let frames: Vec<anyhow::Result<TrajectoryFrame>> = pending
            .par_iter()
            .enumerate()
            .map(|(i, p)| {
                let path_id = first_id + i as u64;
                let mut rec = Recorder::for_config(&batch.sim);
                rollout(
                    &batch.sim,
                    &batch.scene,
                    &p.plans.adversary,
                    &p.plans.independent,
                    Some(&mut rec),
                );
                // Every path of a pair on the same road, drawn from the pair and the seed.
                let kappa = cfg
                    .sim
                    .road
                    .curve
                    .draw(cfg.seed.wrapping_mul(1_000_003) ^ pair_id);
                let frame = to_frame(&rec)
                    .and_then(|f| bend_frame(&f, kappa))
                    .map_err(|source| mlcp_ce::OutputError::Frame { path_id, source })?;
                output::write_frame(self.dir, path_id, &frame)?;
                Ok(frame)
            })
            .collect();
        self.summary.rollouts_recording += pending.len() as u64;
        let mut frames = frames.into_iter().collect::<anyhow::Result<Vec<_>>>()?;
        for (i, p) in pending.iter().enumerate() {
            let path_id = first_id + i as u64;
            let collision_t = p.result.collision.map(|c| c.t);
            let ref_t = match p.path_type {
                PathType::Perturbed | PathType::VariantPerturbed => collision_t.unwrap_or(core_t),
                _ => core_t,
            };
            *bs.paths.entry(p.path_type.as_str().into()).or_default() += 1;
            self.rows.push(PathRow {
                path_id,
                path_type: p.path_type.as_str().into(),
                label: p.path_type.label(),
                pair_id,
                batch_id: batch.id,
                side: batch.side.as_str().into(),
                collision_t,
                ref_t,
                ce_iterations: iterations as u64,
                final_cost: p.cost,
                file: output::frame_file(path_id),
            });
        }
        if self.first_pair.is_none() && frames.len() >= 2 {
            let perturbed = frames.swap_remove(1);
            let vanilla = frames.swap_remove(0);
            self.first_pair = Some((vanilla, perturbed));
        }
        Ok(())
    }

    /// Rewrites the path table and the summary (atomically).
    fn flush(&mut self) -> anyhow::Result<()> {
        let s = &mut self.summary;
        s.count(&self.rows);
        s.wall_time_s = self.start.elapsed().as_secs_f64();
        s.rollouts_total = s.rollouts_search
            + s.rollouts_helpers
            + s.rollouts_recording
            + s.monte_carlo.as_ref().map_or(0, |m| m.rollouts);
        s.ce_rollouts_per_pair =
            (s.pairs_found > 0).then(|| s.rollouts_search as f64 / s.pairs_found as f64);
        output::write_paths(self.dir, &self.rows)?;
        output::write_json(&self.dir.join("summary.json"), &self.summary)?;
        Ok(())
    }

    fn plots(&self) -> anyhow::Result<()> {
        let pd = self.dir.join("plots");
        if let Some((v, p)) = &self.first_pair {
            plot::plot_pair(&pd, &self.cfg.sim.road, v, p)?;
        }
        let g: Vec<(u64, Vec<f64>)> = self
            .summary
            .batches
            .iter()
            .map(|b| (b.batch_id, b.gamma.clone()))
            .collect();
        if !g.is_empty() {
            plot::plot_gamma(&pd, &g)?;
        }
        Ok(())
    }
}
