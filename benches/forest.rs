//! Forest benchmarks on a paper-sized set built at run time (980 windows × 165 features from
//! synthetic cut-in pairs): training time per backend (1 thread and all threads), inference
//! windows/s (rayon), and feature-extraction windows/s.
//!
//! Run: `cargo bench --bench forest` (release). Threads: the `RAYON_NUM_THREADS` default pool for
//! the "all threads" cases, an explicit 1-thread pool for the "1 thread" ones.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use mlcp_features::road::RoadFrame;
use mlcp_features::{window_features, FeatureSpec, Traffic};
use mlcp_frame::TrajectoryFrame;
use mlcp_model::{Backend, CompiledForest, ForestParams};
use mlcp_train::fit_forest;
use mlcp_train::synthetic::{synth_path, SynthKind};
use rand::rngs::StdRng;
use rand::SeedableRng;
use std::hint::black_box;
use std::time::Duration;

/// 140 batches × 7 paths = 980 (frame, t_end, label).
fn paths() -> Vec<(TrajectoryFrame, f64, u8)> {
    let mut rng = StdRng::seed_from_u64(42);
    let mut out = Vec::new();
    for _ in 0..140 {
        for (pk, vk) in [
            (SynthKind::Perturbed, SynthKind::Vanilla),
            (SynthKind::VariantPerturbed, SynthKind::VariantVanilla),
        ] {
            let p = synth_path(pk, &mut rng, None).expect("synthetic frame");
            let r = p.contact_t;
            let v = synth_path(vk, &mut rng, Some(r)).expect("synthetic frame");
            out.push((p.frame, r - 1.0, 1));
            out.push((v.frame, r - 1.0, 0));
        }
        for _ in 0..3 {
            let p = synth_path(SynthKind::Rudimentary, &mut rng, None).expect("synthetic frame");
            let r = p.contact_t;
            out.push((p.frame, r - 1.0, 0));
        }
    }
    out
}

fn windows(paths: &[(TrajectoryFrame, f64, u8)], spec: &FeatureSpec) -> (Vec<f64>, Vec<u8>) {
    let nf = spec.n_features();
    let mut x = vec![0.0; paths.len() * nf];
    let mut y = Vec::with_capacity(paths.len());
    for (i, (f, t_end, label)) in paths.iter().enumerate() {
        let (ego, other) = (f.track(0).expect("ego"), f.track(1).expect("adversary"));
        window_features(
            spec,
            &RoadFrame::from_track(&ego, 3.5),
            &Traffic::new(f.tracks().into_iter().skip(2).collect()),
            &ego,
            &other,
            *t_end,
            &mut x[i * nf..(i + 1) * nf],
        )
        .expect("window inside tracks");
        y.push(*label);
    }
    (x, y)
}

fn bench_fit(c: &mut Criterion) {
    let spec = FeatureSpec::default();
    let (x, y) = windows(&paths(), &spec);
    let nf = spec.n_features();
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("pool");
    let mut g = c.benchmark_group("fit_980x165_100_trees");
    g.sample_size(10).measurement_time(Duration::from_secs(8));
    for backend in [Backend::Cart, Backend::LinfaTrees, Backend::LinfaEnsemble] {
        let p = ForestParams {
            backend,
            ..Default::default()
        };
        let name = format!("{backend:?}");
        g.bench_function(BenchmarkId::new(name.clone(), "1_thread"), |b| {
            b.iter(|| one.install(|| black_box(fit_forest(&x, &y, nf, &p).expect("fit"))))
        });
        if backend != Backend::LinfaEnsemble {
            g.bench_function(BenchmarkId::new(name, "all_threads"), |b| {
                b.iter(|| black_box(fit_forest(&x, &y, nf, &p).expect("fit")))
            });
        }
    }
    g.finish();
}

fn bench_score(c: &mut Criterion) {
    let spec = FeatureSpec::default();
    let (x, y) = windows(&paths(), &spec);
    let nf = spec.n_features();
    let flat = fit_forest(&x, &y, nf, &ForestParams::default()).expect("fit");
    let forest = CompiledForest::new(&flat);
    // 98,000 windows: the set repeated.
    let rows: Vec<f64> = x.iter().copied().cycle().take(x.len() * 100).collect();
    let n = rows.len() / nf;
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("pool");
    let mut g = c.benchmark_group("score_100_trees");
    g.throughput(Throughput::Elements(n as u64)).sample_size(20);
    g.bench_function("all_threads", |b| {
        b.iter(|| black_box(forest.score_rows(&rows)))
    });
    g.bench_function("1_thread", |b| {
        b.iter(|| one.install(|| black_box(forest.score_rows(&rows))))
    });
    g.bench_function("1_thread_plain_walk", |b| {
        b.iter(|| black_box(rows.chunks_exact(nf).map(|r| flat.score(r)).sum::<f64>()))
    });
    g.finish();
}

fn bench_features(c: &mut Criterion) {
    let spec = FeatureSpec::default();
    let paths = paths();
    let nf = spec.n_features();
    let mut out = vec![0.0; nf];
    // Slide t_end over each pair's last 3 s every 0.05 s: 61 windows per path.
    let per_path = 61;
    let mut g = c.benchmark_group("window_features");
    g.throughput(Throughput::Elements((paths.len() * per_path) as u64))
        .sample_size(20);
    g.bench_function("1_thread_sliding", |b| {
        b.iter(|| {
            for (f, t_end, _) in &paths {
                let (ego, other) = (f.track(0).expect("ego"), f.track(1).expect("adversary"));
                let road = RoadFrame::from_track(&ego, 3.5);
                let traffic = Traffic::new(f.tracks().into_iter().skip(2).collect());
                for k in 0..per_path {
                    let t = t_end + 1.0 - k as f64 * 0.05;
                    let _ = window_features(&spec, &road, &traffic, &ego, &other, t, &mut out);
                    black_box(&out);
                }
            }
        })
    });
    g.finish();
}

criterion_group!(benches, bench_fit, bench_score, bench_features);
criterion_main!(benches);
