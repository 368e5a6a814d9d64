//! Recorded rollouts as canonical trajectory frames (actor 0 ego, 1 adversary, 2 independent).

use super::world::Recorder;
use mlcp_frame::{FrameBuilder, FrameError, TrajectoryFrame};

/// Builds the canonical frame of what `rec` holds (trusted: simulator data is SI by construction).
pub fn to_frame(rec: &Recorder) -> Result<TrajectoryFrame, FrameError> {
    let n: usize = rec.tracks.iter().map(Vec::len).sum();
    let mut b = FrameBuilder::with_capacity(n).trusted();
    for track in &rec.tracks {
        for s in track {
            b.push_sample(*s);
        }
    }
    Ok(b.finish()?.0)
}
