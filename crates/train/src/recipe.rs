//! How the bundled model is rebuilt: the one command
//! (`scripts/rebuild_model.sh`), and a fingerprint of the recipe's data that a test can check
//! without regenerating all of it — the SHA-256 of the frames of the first
//! [`SAMPLE_PER_FAMILY`] logs of every wide family (listed in the data's `families.csv`), which
//! the scripted generator rebuilds in a second.

use crate::data::DataError;
use mlcp_ce::output::frame_file;
use sha2::{Digest, Sha256};
use std::path::Path;

pub use mlcp_model::card::{Recipe, REBUILD_COMMAND, SAMPLE_PER_FAMILY};

/// The first [`SAMPLE_PER_FAMILY`] path ids of every family in `families.csv` text, in the
/// file's order.
pub fn sample_ids(listing: &str) -> Vec<u64> {
    let mut seen: Vec<(String, usize)> = Vec::new();
    let mut ids = Vec::new();
    for line in listing.lines().skip(1) {
        let mut f = line.split(',');
        let (Some(id), Some(family)) = (f.next(), f.next()) else {
            continue;
        };
        let Ok(id) = id.parse::<u64>() else { continue };
        let i = match seen.iter().position(|(name, _)| name == family) {
            Some(i) => i,
            None => {
                seen.push((family.to_string(), 0));
                seen.len() - 1
            }
        };
        if seen[i].1 < SAMPLE_PER_FAMILY {
            seen[i].1 += 1;
            ids.push(id);
        }
    }
    ids
}

/// The fingerprint of a data directory with a `families.csv` (None without one).
pub fn family_sample_hash(dir: &Path) -> Result<Option<(String, usize)>, DataError> {
    let listing_path = dir.join("families.csv");
    let Ok(listing) = std::fs::read_to_string(&listing_path) else {
        return Ok(None);
    };
    let mut h = Sha256::new();
    for id in sample_ids(&listing) {
        let path = dir.join(frame_file(id));
        let bytes = std::fs::read(&path).map_err(|source| DataError::Io { path, source })?;
        h.update(&bytes);
    }
    let hex = h.finalize().iter().map(|b| format!("{b:02x}")).collect();
    Ok(Some((hex, listing.lines().count().saturating_sub(1))))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sample_ids_take_the_first_of_each_family_in_order() {
        let listing = "path_id,family,label,noisy\n5,a,1,false\n6,a,1,true\n7,a,1,false\n9,b,0,false\nbad\n10,b,0,true\n11,b,0,false\n";
        assert_eq!(sample_ids(listing), vec![5, 6, 9, 10]);
    }
}
