//! Simulator throughput: vehicle-steps per second on one core (one rollout = 3 vehicles x 200
//! steps of 0.05 s, lane keeping and a cut-in), and a parallel CE-style batch of rollouts.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use mlcp_ce::{draw_batch, GenerateConfig, WorldPlans};
use mlcp_sim::{rollout, ActorPlan, Scene, SimConfig, Start};
use rand::SeedableRng;
use std::hint::black_box;

fn scene(cfg: &SimConfig) -> Scene {
    let r = cfg.road;
    Scene {
        ego: Start {
            x: 0.0,
            y: r.lane_y(2),
            v: 25.0,
        },
        adversary: Start {
            x: 12.0,
            y: r.lane_y(1),
            v: 24.0,
        },
        independent: Start {
            x: 0.0,
            y: r.lane_y(0),
            v: 24.0,
        },
    }
}

fn single_core(c: &mut Criterion) {
    let cfg = SimConfig::default();
    let k = cfg.decision_steps();
    let sc = scene(&cfg);
    let mut cut_in = ActorPlan::constant(k, 2, 0.3);
    cut_in.cells[5..].iter_mut().for_each(|x| *x = 4);
    let ind = ActorPlan::constant(k, 0, 0.0);
    let steps = (cfg.n_steps() + 1) as u64 * 3;
    let mut g = c.benchmark_group("rollout");
    g.throughput(Throughput::Elements(steps));
    g.bench_function("lane_keeping_vehicle_steps", |b| {
        let keep = ActorPlan::constant(k, 2, 0.0);
        b.iter(|| black_box(rollout(&cfg, &sc, black_box(&keep), &ind, None)))
    });
    g.bench_function("cut_in_vehicle_steps", |b| {
        b.iter(|| black_box(rollout(&cfg, &sc, black_box(&cut_in), &ind, None)))
    });
    g.finish();
}

fn ce_batch(c: &mut Criterion) {
    let cfg = GenerateConfig::default();
    let batch = draw_batch(&cfg, 0);
    let mut rng = rand::rngs::StdRng::seed_from_u64(1);
    let plans: Vec<WorldPlans> = (0..400)
        .map(|_| {
            let mut w = WorldPlans::default();
            batch.initial.sample(&mut rng, &mut w);
            w
        })
        .collect();
    let mut g = c.benchmark_group("ce");
    g.throughput(Throughput::Elements(400));
    g.bench_function("400_rollouts_parallel", |b| {
        use rayon::prelude::*;
        b.iter(|| {
            plans
                .par_iter()
                .map(|w| rollout(&cfg.sim, &batch.scene, &w.adversary, &w.independent, None).steps)
                .sum::<usize>()
        })
    });
    g.finish();
}

criterion_group!(benches, single_core, ce_batch);
criterion_main!(benches);
