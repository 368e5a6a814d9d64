//! The bundled model's recipe (issue 13, item 5): its card names the one rebuild command and the
//! generation command, and the first frames of every wide family that command writes hash to the
//! card's fingerprint. Regenerating all 3,151 paths takes minutes, so the test rebuilds only the
//! fingerprinted part (the first logs of each family, by the same seeds) and hashes it as
//! `train` did.

use mlcp_audit::ce::families::family_paths;
use mlcp_audit::ce::GenerateConfig;
use mlcp_audit::mlcp::recipe::{family_sample_hash, REBUILD_COMMAND, SAMPLE_PER_FAMILY};
use mlcp_audit::sim::BehaviourSpace;

fn card() -> serde_json::Value {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/models/default.card.json");
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn card_names_the_rebuild_script_and_its_generation_command() {
    let c = card();
    let r = &c["data"]["recipe"];
    assert_eq!(r["rebuild"], REBUILD_COMMAND);
    let script = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scripts/rebuild_model.sh"
    ))
    .unwrap();
    let generate = r["generate"].as_str().unwrap();
    let args = generate.strip_prefix("mlcp-audit generate ").unwrap();
    let args = args.replace("data/gen-default", "\"$data\"");
    assert!(script.contains(&args), "script lacks `{args}`");
    let fpr = c["threshold"]["alert_fpr"].as_f64().unwrap();
    assert!(
        script.contains(&format!("--alert-fpr {fpr}")),
        "script lacks alert-fpr {fpr}"
    );
}

#[test]
fn recipe_family_frames_hash_to_the_card() {
    let c = card();
    let want = c["data"]["recipe"]["family_sample_sha256"]
        .as_str()
        .unwrap();
    let seed = c["data"]["generator_seed"].as_u64().unwrap();
    let cfg = GenerateConfig::default();
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir_all(dir.path().join("frames")).unwrap();
    // A few extra seeds per family so that a rejected seed cannot shorten the sample (the
    // scale sets only how many logs each family gets, not what they are).
    let space = BehaviourSpace {
        scale: (SAMPLE_PER_FAMILY + 2) as f64,
        ..cfg.behaviour.clone()
    };
    family_paths(dir.path(), 1, seed, 0, 0, &space, &cfg.sim.road.curve).unwrap();
    let (got, _) = family_sample_hash(dir.path()).unwrap().unwrap();
    assert_eq!(
        got, want,
        "the recipe no longer rebuilds the bundled model's data"
    );
}
