//! Property tests of the rollout: for random hybrid paths the reported first collision is
//! exactly the first recorded sample where two boxes overlap, and runs are deterministic.

use mlcp_frame::geom::Obb;
use mlcp_sim::{rollout, to_frame, ActorPlan, Recorder, Scene, SimConfig, Start};
use proptest::prelude::*;

fn plan(cells: Vec<usize>, accel: Vec<f64>) -> ActorPlan {
    ActorPlan { cells, accel }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn collision_is_the_first_overlap(
        adv_cells in prop::collection::vec(0usize..9, 10),
        adv_acc in prop::collection::vec(-3.0..2.0f64, 10),
        ind_cells in prop::collection::vec(0usize..9, 10),
        ind_acc in prop::collection::vec(-3.0..2.0f64, 10),
        dx in -10.0..25.0f64,
    ) {
        let cfg = SimConfig::default();
        let r = cfg.road;
        let scene = Scene {
            ego: Start { x: 0.0, y: r.lane_y(2), v: 25.0 },
            adversary: Start { x: dx, y: r.lane_y(1), v: 25.0 },
            independent: Start { x: dx + 10.0, y: r.lane_y(0), v: 25.0 },
        };
        let (a, i) = (plan(adv_cells, adv_acc), plan(ind_cells, ind_acc));
        let mut rec = Recorder::for_config(&cfg);
        let res = rollout(&cfg, &scene, &a, &i, Some(&mut rec));
        prop_assert_eq!(res, rollout(&cfg, &scene, &a, &i, None));
        let f = to_frame(&rec).unwrap();
        let tracks = f.tracks();
        let n = tracks[0].len();
        let bx = |id: usize, k: usize| {
            let t = &tracks[id];
            Obb::new(t.x[k], t.y[k], t.yaw[k], t.length[k], t.width[k])
        };
        let first = (0..n).find_map(|k| {
            [(0, 1), (0, 2), (1, 2)].into_iter().find(|&(p, q)| bx(p, k).overlaps(&bx(q, k))).map(|pq| (k, pq))
        });
        match res.collision {
            Some(c) => {
                let (k, (p, q)) = first.expect("recorded overlap");
                prop_assert_eq!(k, n - 1);
                prop_assert_eq!((p as u64, q as u64), (c.a, c.b));
                prop_assert!((tracks[0].t[k] - c.t).abs() < 1e-9);
            }
            None => prop_assert!(first.is_none()),
        }
    }
}
