//! `generate --estimate`: the importance-sampling estimate of P(collision) agrees with a
//! large-budget plain Monte Carlo reference on an encounter where Monte Carlo can still get the
//! answer (P ~ 1e-3, 100,000 reference rollouts).

use mlcp_ce::estimate::plain_monte_carlo;
use mlcp_ce::GenerateConfig;
use std::process::Command;

/// The default encounter (P ~ 1e-3), with fewer importance samples.
const CONFIG: &str = "\
[estimate]
is_samples = 10000
[run]
monte_carlo_baseline = false
";

#[test]
fn importance_sampling_matches_a_large_monte_carlo_reference() {
    let dir = tempfile::tempdir().unwrap();
    let cfg_path = dir.path().join("est.toml");
    std::fs::write(&cfg_path, CONFIG).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_mlcp-audit"))
        .args(["-q", "generate", "--batches", "0", "--estimate", "--config"])
        .arg(&cfg_path)
        .arg("--out")
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let e: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("estimate.json")).unwrap())
            .unwrap();
    let (p_is, se_is) = (e["p_is"].as_f64().unwrap(), e["se_is"].as_f64().unwrap());
    let (p_mc, se_mc) = (e["p_mc"].as_f64().unwrap(), e["se_mc"].as_f64().unwrap());
    assert!(
        e["levels"]
            .as_array()
            .unwrap()
            .last()
            .unwrap()
            .as_f64()
            .unwrap()
            == 0.0
    );
    // Reference: plain Monte Carlo with a large budget, independent draws.
    let cfg = GenerateConfig::from_toml(CONFIG).unwrap();
    let n = 100_000;
    let k = plain_monte_carlo(&cfg, n, 99);
    let p_ref = k as f64 / n as f64;
    let se_ref = (p_ref * (1.0 - p_ref) / n as f64).sqrt();
    assert!(k >= 50, "the reference must see the event: {k}");
    let tol = 3.0 * (se_is * se_is + se_ref * se_ref).sqrt();
    assert!(
        (p_is - p_ref).abs() <= tol,
        "IS {p_is} +- {se_is} vs reference {p_ref} +- {se_ref}"
    );
    assert!((p_mc - p_ref).abs() <= 3.0 * (se_mc * se_mc + se_ref * se_ref).sqrt());
    assert!(
        se_is > 0.0 && e["is_hits"].as_u64().unwrap() > 100,
        "v must hit the event often"
    );
}
