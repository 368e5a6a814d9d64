//! The bundled model's recipe (issue 13, item 5): its card names the one rebuild command and the
//! generation command, and the first frames of every wide family that command writes hash to the
//! card's fingerprint. Regenerating all 3,151 paths takes minutes, so the test rebuilds only the
//! fingerprinted part (the first logs of each family, by the same seeds) and hashes it as
//! `train` did.

use mlcp_ce::families::family_paths;
use mlcp_ce::GenerateConfig;
use mlcp_sim::BehaviourSpace;
use mlcp_train::recipe::{family_sample_hash, REBUILD_COMMAND, SAMPLE_PER_FAMILY};

fn card() -> serde_json::Value {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../models/default.card.json"
    );
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn card_names_the_rebuild_script_and_its_generation_command() {
    let c = card();
    let r = &c["data"]["recipe"];
    assert_eq!(r["rebuild"], REBUILD_COMMAND);
    let script = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scripts/rebuild_model.sh"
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
    // Every option the script passes to `train` is on the card's command with the same value,
    // so the card records how the bundled model was trained (not only its data).
    let card_cmd: Vec<&str> = c["command"].as_str().unwrap().split_whitespace().collect();
    let train = train_options(&script);
    assert!(
        train.len() >= 5,
        "no train options in the script: {train:?}"
    );
    for (flag, value) in &train {
        if matches!(flag.as_str(), "--data" | "--out") {
            continue;
        }
        let at = card_cmd
            .iter()
            .position(|t| t == flag)
            .unwrap_or_else(|| panic!("the card's command lacks {flag}: {card_cmd:?}"));
        if let Some(v) = value {
            assert_eq!(card_cmd.get(at + 1), Some(&v.as_str()), "{flag}");
        }
    }
}

/// The `train` invocation's options in the rebuild script (continuation lines joined), as
/// (flag, value) pairs; a flag followed by another flag has no value.
fn train_options(script: &str) -> Vec<(String, Option<String>)> {
    let joined = script.replace("\\\n", " ");
    let line = joined
        .lines()
        .find(|l| l.contains("\" train "))
        .expect("the script runs `train`");
    let tokens: Vec<&str> = line.split_whitespace().collect();
    let start = tokens.iter().position(|t| *t == "train").unwrap() + 1;
    let mut out = Vec::new();
    let mut i = start;
    while i < tokens.len() {
        let flag = tokens[i];
        assert!(flag.starts_with("--"), "unexpected `{flag}` in `{line}`");
        let value = tokens
            .get(i + 1)
            .filter(|v| !v.starts_with("--"))
            .map(|v| v.to_string());
        i += if value.is_some() { 2 } else { 1 };
        out.push((flag.to_string(), value));
    }
    out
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
