//! Planar geometry shared by the simulator and the log scanner: oriented bounding boxes, an
//! exact overlap test by the separating-axis theorem, and their exact distance.

/// An oriented rectangle: centre, heading (rad, CCW from world x), length along the heading and
/// width across it (metres).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Obb {
    pub cx: f64,
    pub cy: f64,
    pub yaw: f64,
    pub length: f64,
    pub width: f64,
}

impl Obb {
    pub fn new(cx: f64, cy: f64, yaw: f64, length: f64, width: f64) -> Self {
        Obb {
            cx,
            cy,
            yaw,
            length,
            width,
        }
    }

    /// The four corners, counter-clockwise from front-left.
    pub fn corners(&self) -> [(f64, f64); 4] {
        let (s, c) = self.yaw.sin_cos();
        let (hl, hw) = (self.length / 2.0, self.width / 2.0);
        let pt = |a: f64, b: f64| (self.cx + a * c - b * s, self.cy + a * s + b * c);
        [pt(hl, hw), pt(-hl, hw), pt(-hl, -hw), pt(hl, -hw)]
    }

    /// Radius of the circumscribed circle.
    pub fn radius(&self) -> f64 {
        0.5 * self.length.hypot(self.width)
    }

    /// Exact overlap test (touching counts as overlap) by the separating-axis theorem: two
    /// rectangles are disjoint iff one of their four edge normals separates their projections.
    pub fn overlaps(&self, other: &Obb) -> bool {
        let (dx, dy) = (other.cx - self.cx, other.cy - self.cy);
        let r = self.radius() + other.radius();
        if dx * dx + dy * dy > r * r {
            return false;
        }
        let (s1, c1) = self.yaw.sin_cos();
        let (s2, c2) = other.yaw.sin_cos();
        let axes = [(c1, s1), (-s1, c1), (c2, s2), (-s2, c2)];
        let half = |ux: f64, uy: f64, c: f64, s: f64, l: f64, w: f64| {
            0.5 * l * (ux * c + uy * s).abs() + 0.5 * w * (-ux * s + uy * c).abs()
        };
        for (ux, uy) in axes {
            let dist = (dx * ux + dy * uy).abs();
            let ra = half(ux, uy, c1, s1, self.length, self.width);
            let rb = half(ux, uy, c2, s2, other.length, other.width);
            if dist > ra + rb {
                return false;
            }
        }
        true
    }

    /// Smallest distance between the two rectangles' boundaries when disjoint (0 when they
    /// overlap): the largest separating gap over the four SAT axes, a lower bound that is exact
    /// for aligned boxes.
    pub fn gap(&self, other: &Obb) -> f64 {
        self.separation(other).max(0.0)
    }

    /// Exact distance between the two rectangles (0 when they overlap). For disjoint convex
    /// polygons the smallest distance is reached at a corner of one of them, so it is the
    /// smallest distance from a corner of either box to an edge of the other. Never below
    /// [`Obb::gap`], equal to it when the boxes are aligned and offset along one axis.
    pub fn distance(&self, other: &Obb) -> f64 {
        if self.overlaps(other) {
            return 0.0;
        }
        let (a, b) = (self.corners(), other.corners());
        let mut best = f64::INFINITY;
        for (p, q) in [(&a, &b), (&b, &a)] {
            for &pt in p {
                for i in 0..4 {
                    best = best.min(point_segment(pt, q[i], q[(i + 1) % 4]));
                }
            }
        }
        best
    }

    /// Signed separation along the best SAT axis: positive when disjoint (a lower bound on the
    /// gap), negative when overlapping (minus the smallest penetration depth over the axes).
    pub fn separation(&self, other: &Obb) -> f64 {
        let (dx, dy) = (other.cx - self.cx, other.cy - self.cy);
        let (s1, c1) = self.yaw.sin_cos();
        let (s2, c2) = other.yaw.sin_cos();
        let axes = [(c1, s1), (-s1, c1), (c2, s2), (-s2, c2)];
        let half = |ux: f64, uy: f64, c: f64, s: f64, l: f64, w: f64| {
            0.5 * l * (ux * c + uy * s).abs() + 0.5 * w * (-ux * s + uy * c).abs()
        };
        let mut best = f64::NEG_INFINITY;
        for (ux, uy) in axes {
            let dist = (dx * ux + dy * uy).abs();
            let ra = half(ux, uy, c1, s1, self.length, self.width);
            let rb = half(ux, uy, c2, s2, other.length, other.width);
            best = best.max(dist - ra - rb);
        }
        best
    }
}

/// Distance from point `p` to the segment `q0`–`q1`.
fn point_segment(p: (f64, f64), q0: (f64, f64), q1: (f64, f64)) -> f64 {
    let (dx, dy) = (q1.0 - q0.0, q1.1 - q0.1);
    let d2 = dx * dx + dy * dy;
    let t = if d2 > 0.0 {
        (((p.0 - q0.0) * dx + (p.1 - q0.1) * dy) / d2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p.0 - q0.0 - t * dx).hypot(p.1 - q0.1 - t * dy)
}

/// Point-in-convex-polygon test for the corners (used by tests as an independent check).
pub fn point_in_obb(b: &Obb, px: f64, py: f64) -> bool {
    let (s, c) = b.yaw.sin_cos();
    let (dx, dy) = (px - b.cx, py - b.cy);
    let a = dx * c + dy * s;
    let w = -dx * s + dy * c;
    a.abs() <= b.length / 2.0 + 1e-12 && w.abs() <= b.width / 2.0 + 1e-12
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn segs_intersect(p1: (f64, f64), p2: (f64, f64), q1: (f64, f64), q2: (f64, f64)) -> bool {
        let cross = |o: (f64, f64), a: (f64, f64), b: (f64, f64)| {
            (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0)
        };
        let d1 = cross(q1, q2, p1);
        let d2 = cross(q1, q2, p2);
        let d3 = cross(p1, p2, q1);
        let d4 = cross(p1, p2, q2);
        (d1 * d2 < 0.0) && (d3 * d4 < 0.0)
    }

    /// Independent overlap check: a corner inside the other box, or crossing edges.
    fn brute_overlap(a: &Obb, b: &Obb) -> bool {
        let (ca, cb) = (a.corners(), b.corners());
        if ca.iter().any(|&(x, y)| point_in_obb(b, x, y))
            || cb.iter().any(|&(x, y)| point_in_obb(a, x, y))
        {
            return true;
        }
        for i in 0..4 {
            for j in 0..4 {
                if segs_intersect(ca[i], ca[(i + 1) % 4], cb[j], cb[(j + 1) % 4]) {
                    return true;
                }
            }
        }
        false
    }

    /// A box centred within ±`r` m of the origin, any heading, 0.5–6 m long and 0.5–3 m wide.
    fn obb_within(r: f64) -> impl Strategy<Value = Obb> {
        (-r..r, -r..r, -3.2..3.2f64, 0.5..6.0f64, 0.5..3.0f64)
            .prop_map(|(x, y, yaw, l, w)| Obb::new(x, y, yaw, l, w))
    }

    #[test]
    fn aligned_boxes() {
        let a = Obb::new(0.0, 0.0, 0.0, 4.5, 1.8);
        assert!(a.overlaps(&Obb::new(4.4, 0.0, 0.0, 4.5, 1.8)));
        assert!(!a.overlaps(&Obb::new(4.6, 0.0, 0.0, 4.5, 1.8)));
        assert!(!a.overlaps(&Obb::new(0.0, 1.9, 0.0, 4.5, 1.8)));
        assert!((a.gap(&Obb::new(10.0, 0.0, 0.0, 4.5, 1.8)) - 5.5).abs() < 1e-12);
        assert!((a.distance(&Obb::new(10.0, 0.0, 0.0, 4.5, 1.8)) - 5.5).abs() < 1e-12);
        assert_eq!(a.distance(&Obb::new(4.4, 0.0, 0.0, 4.5, 1.8)), 0.0);
    }

    #[test]
    fn distance_of_boxes_offset_along_and_across_is_corner_to_corner() {
        // Offset 3 m beyond the ends and 4 m beside: the nearest corners are 3-4-5 apart,
        // where the separating-axis gap reads only the larger of the two offsets.
        let a = Obb::new(0.0, 0.0, 0.0, 4.0, 2.0);
        let b = Obb::new(4.0 + 3.0, 2.0 + 4.0, 0.0, 4.0, 2.0);
        assert!((a.distance(&b) - 5.0).abs() < 1e-12);
        assert!((a.gap(&b) - 4.0).abs() < 1e-12);
    }

    #[test]
    fn rotated_corner_case() {
        // A box rotated 45° whose corner pokes into the other's side.
        let a = Obb::new(0.0, 0.0, 0.0, 4.0, 2.0);
        let d = 1.0 + 2f64.sqrt() * 0.5 - 0.05;
        assert!(a.overlaps(&Obb::new(0.0, d, std::f64::consts::FRAC_PI_4, 1.0, 1.0)));
        assert!(!a.overlaps(&Obb::new(
            0.0,
            d + 0.1,
            std::f64::consts::FRAC_PI_4,
            1.0,
            1.0
        )));
    }

    proptest! {
        #[test]
        fn sat_agrees_with_brute_force(a in obb_within(5.0), b in obb_within(5.0)) {
            let sat = a.overlaps(&b);
            // Skip razor-thin contacts where floating point decides.
            let g = a.separation(&b);
            prop_assume!(g.abs() > 1e-6);
            prop_assert_eq!(sat, brute_overlap(&a, &b));
            prop_assert_eq!(sat, b.overlaps(&a));
            if !sat { prop_assert!(g > 0.0); }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        #[test]
        fn distance_is_the_smallest_distance_between_the_boundaries(
            a in obb_within(8.0),
            b in obb_within(8.0),
        ) {
            let d = a.distance(&b);
            prop_assert!((d - b.distance(&a)).abs() < 1e-9);
            prop_assert!(d >= a.gap(&b) - 1e-9, "distance {} below the SAT gap {}", d, a.gap(&b));
            if a.overlaps(&b) {
                prop_assert_eq!(d, 0.0);
            } else {
                // Brute force: points every ≤ 2 cm along both boundaries. The sampled minimum
                // is at least the exact distance and exceeds it by at most the spacing.
                let pts = |o: &Obb| {
                    let c = o.corners();
                    let mut v = Vec::new();
                    for i in 0..4 {
                        let (p, q) = (c[i], c[(i + 1) % 4]);
                        let n = ((q.0 - p.0).hypot(q.1 - p.1) / 0.02).ceil() as usize;
                        v.extend((0..n).map(|k| {
                            let f = k as f64 / n as f64;
                            (p.0 + f * (q.0 - p.0), p.1 + f * (q.1 - p.1))
                        }));
                    }
                    v
                };
                let (pa, pb) = (pts(&a), pts(&b));
                let sampled = pa
                    .iter()
                    .flat_map(|p| pb.iter().map(move |q| (p.0 - q.0).hypot(p.1 - q.1)))
                    .fold(f64::INFINITY, f64::min);
                prop_assert!(sampled >= d - 1e-9, "sampled {} below exact {}", sampled, d);
                prop_assert!(sampled <= d + 0.021, "sampled {} far above exact {}", sampled, d);
            }
        }
    }
}
