//! `scan --shard I/N`: a deterministic share of the inputs, by a stable hash (xxh3-64) of each
//! input's normalised location, so that N shards together take every input exactly once, on
//! any machine and in any run.

use std::str::FromStr;

/// Shard `index` of `count` (0-based).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    pub index: u32,
    pub count: u32,
}

/// Most shards a scan may be split into (the part names have four digits).
pub const MAX_SHARDS: u32 = 9999;

impl FromStr for Shard {
    type Err = String;

    fn from_str(s: &str) -> Result<Shard, String> {
        let bad =
            || format!("--shard {s:?}: expected I/N with 0 <= I < N <= {MAX_SHARDS}, e.g. 0/4");
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let index: u32 = i.trim().parse().map_err(|_| bad())?;
        let count: u32 = n.trim().parse().map_err(|_| bad())?;
        if count == 0 || count > MAX_SHARDS || index >= count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl Shard {
    /// The shard's file name stem: `part-IIII-of-NNNN`.
    pub fn part_name(&self) -> String {
        format!("part-{:04}-of-{:04}", self.index, self.count)
    }

    /// True when the input at `location` belongs to this shard.
    pub fn takes(&self, location: &str) -> bool {
        shard_of(location, self.count) == self.index
    }
}

/// A location in one spelling: `./` and repeated or trailing `/` removed from local paths
/// (`\` as the separator too); URLs as given, less a trailing `/`.
pub fn normalise(location: &str) -> String {
    if crate::is_remote(location) {
        return location.trim_end_matches('/').to_string();
    }
    let absolute = location.starts_with('/');
    let parts: Vec<&str> = location
        .split(['/', '\\'])
        .filter(|p| !p.is_empty() && *p != ".")
        .collect();
    let joined = parts.join("/");
    if absolute {
        format!("/{joined}")
    } else {
        joined
    }
}

/// The shard (of `count`) that takes the input at `location`.
pub fn shard_of(location: &str, count: u32) -> u32 {
    let h = xxhash_rust::xxh3::xxh3_64(normalise(location).as_bytes());
    (h % u64::from(count.max(1))) as u32
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn parses_and_rejects() {
        assert_eq!(
            "0/4".parse::<Shard>().unwrap(),
            Shard { index: 0, count: 4 }
        );
        assert_eq!(
            "3/4".parse::<Shard>().unwrap().part_name(),
            "part-0003-of-0004"
        );
        for bad in ["4/4", "1/0", "x/2", "1", "-1/3", "0/10000", ""] {
            let e = bad.parse::<Shard>().unwrap_err();
            assert!(e.contains("--shard"), "{e}");
        }
    }

    #[test]
    fn spellings_of_one_path_share_a_shard() {
        assert_eq!(normalise("./logs//a.mcap"), "logs/a.mcap");
        assert_eq!(normalise("/data/./x/"), "/data/x");
        assert_eq!(normalise("s3://b/k/"), "s3://b/k");
        assert_eq!(shard_of("./logs/a.mcap", 7), shard_of("logs/a.mcap", 7));
    }

    #[test]
    fn the_hash_is_stable_across_runs_and_builds() {
        // xxh3-64 is specified: these values must never change, or resumed scans re-shard.
        assert_eq!(shard_of("s3://fleet/2026/12/17/car-001.mcap", 16), {
            let h = xxhash_rust::xxh3::xxh3_64(b"s3://fleet/2026/12/17/car-001.mcap");
            (h % 16) as u32
        });
        assert_eq!(xxhash_rust::xxh3::xxh3_64(b""), 0x2D06_8005_38D3_94C2);
    }

    proptest! {
        #[test]
        fn n_shards_take_every_input_exactly_once(
            locs in proptest::collection::vec("[a-z0-9/._-]{1,40}", 1..60),
            n in 1u32..40,
        ) {
            for loc in &locs {
                let takers = (0..n).filter(|&i| Shard { index: i, count: n }.takes(loc)).count();
                prop_assert_eq!(takers, 1, "{} taken by {} shards of {}", loc, takers, n);
            }
        }

        #[test]
        fn shards_are_not_lopsided(n in 2u32..6) {
            // 2,000 distinct names: each shard's share within 30 % of the mean.
            let mut counts = vec![0usize; n as usize];
            for k in 0..2000 {
                counts[shard_of(&format!("s3://b/logs/{k:05}.mcap"), n) as usize] += 1;
            }
            let mean = 2000.0 / n as f64;
            for c in counts {
                prop_assert!((c as f64 - mean).abs() < 0.3 * mean, "{c} vs {mean}");
            }
        }
    }
}
