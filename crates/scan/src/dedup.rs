//! Each-vehicle mode (logs without an ego): every pair is scanned from both sides, so the same
//! danger can alert as (A, B) and as (B, A). One alert per unordered pair and moment is kept.

use super::events::{Event, EventKind};
use std::collections::BTreeMap;

/// Keeps, per unordered pair, the alerts that do not overlap an earlier-starting one (within
/// `merge_gap_s`; at equal start the lower ego id wins). A dropped alert's match to a
/// collision (and its lead time, when longer) passes to the alert that stays; the collision
/// then carries the longest lead over both sides. Collisions and contacts pass through.
pub fn once_per_unordered_pair(events: Vec<Event>, merge_gap_s: f64) -> Vec<Event> {
    let mut groups: BTreeMap<(u64, u64), Vec<Event>> = BTreeMap::new();
    for e in events {
        let key = (e.ego_id.min(e.other_id), e.ego_id.max(e.other_id));
        groups.entry(key).or_default().push(e);
    }
    let mut out = Vec::new();
    for (_, mut g) in groups {
        g.sort_by(|a, b| {
            a.start_t
                .total_cmp(&b.start_t)
                .then(a.ego_id.cmp(&b.ego_id))
        });
        let mut kept: Vec<Event> = Vec::new();
        let mut others: Vec<Event> = Vec::new();
        for e in g {
            if e.kind != EventKind::Alert {
                others.push(e);
                continue;
            }
            let overlap = kept
                .iter_mut()
                .find(|k| e.start_t <= k.end_t + merge_gap_s && k.start_t <= e.end_t + merge_gap_s);
            match overlap {
                Some(k) => {
                    if e.collision_t.is_some() && e.lead_time_s > k.lead_time_s {
                        k.collision_t = e.collision_t;
                        k.lead_time_s = e.lead_time_s;
                    }
                }
                None => kept.push(e),
            }
        }
        for c in others.iter_mut().filter(|c| c.kind == EventKind::Collision) {
            let best = kept
                .iter()
                .filter(|k| k.collision_t == c.collision_t)
                .filter_map(|k| k.lead_time_s)
                .fold(None, |m: Option<f64>, l| Some(m.map_or(l, |m| m.max(l))));
            if best.is_some() {
                c.lead_time_s = best;
            }
        }
        out.extend(kept);
        out.extend(others);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use mlcp_fault::{FaultVerdict, Party, Rule};

    fn alert(ego: u64, other: u64, t0: f64, t1: f64, tc: Option<f64>) -> Event {
        Event {
            ego_id: ego,
            other_id: other,
            kind: EventKind::Alert,
            start_t: t0,
            end_t: t1,
            peak_score: Some(0.9),
            peak_t: Some(t0),
            collision_t: tc,
            lead_time_s: tc.map(|tc| tc - t0),
            source: None,
            fault: FaultVerdict {
                at_fault: Party::Unclear,
                at_fault_id: None,
                rule: Rule::Unclear,
                evidence: String::new(),
            },
        }
    }

    #[test]
    fn the_two_sides_of_one_danger_give_one_alert() {
        let mut coll = alert(1, 2, 6.0, 6.0, Some(6.0));
        coll.kind = EventKind::Collision;
        coll.lead_time_s = Some(0.5);
        let ev = vec![
            alert(1, 2, 5.5, 5.8, Some(6.0)),
            alert(2, 1, 4.6, 5.6, Some(6.0)),
            alert(2, 1, 20.0, 20.4, None),
            coll,
        ];
        let out = once_per_unordered_pair(ev, 1.0);
        let alerts: Vec<&Event> = out.iter().filter(|e| e.kind == EventKind::Alert).collect();
        assert_eq!(alerts.len(), 2, "{out:?}");
        assert_eq!((alerts[0].ego_id, alerts[0].start_t), (2, 4.6));
        assert_eq!(alerts[1].start_t, 20.0);
        let c = out.iter().find(|e| e.kind == EventKind::Collision).unwrap();
        assert!((c.lead_time_s.unwrap() - 1.4).abs() < 1e-12, "{c:?}");
    }
}
