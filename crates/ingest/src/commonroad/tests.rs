//! Unit tests of the CommonRoad reader on small hand-written scenarios.

use super::*;
use proptest::prelude::*;

/// One state; `accel` is omitted when `None`.
fn st(tag: &str, step: u32, x: f64, y: f64, theta: f64, v: f64, accel: Option<f64>) -> String {
    let a = accel
        .map(|a| format!("<acceleration><exact>{a}</exact></acceleration>"))
        .unwrap_or_default();
    format!(
        "<{tag}><position><point><x>{x}</x><y>{y}</y></point></position>\
         <orientation><exact>{theta}</exact></orientation><time><exact>{step}</exact></time>\
         <velocity><exact>{v}</exact></velocity>{a}</{tag}>"
    )
}

/// A dynamic obstacle moving at `v` along `theta` for `n` steps of 0.1 s.
fn obstacle_xml(id: u64, kind: &str, theta: f64, v: f64, n: u32, accel: bool) -> String {
    let (s, c) = theta.sin_cos();
    let state = |tag: &str, k: u32| {
        let d = v * 0.1 * k as f64;
        st(
            tag,
            k,
            10.0 + d * c,
            5.0 + d * s,
            theta,
            v,
            accel.then_some(0.0),
        )
    };
    let traj: String = (1..n).map(|k| state("state", k)).collect();
    format!(
        "<dynamicObstacle id=\"{id}\"><type>{kind}</type><shape><rectangle><length>4.5</length>\
         <width>1.8</width></rectangle></shape>{}<trajectory>{traj}</trajectory></dynamicObstacle>",
        state("initialState", 0)
    )
}

fn scenario(body: &str) -> String {
    format!(
        "<?xml version='1.0' encoding='UTF-8'?>\n<commonRoad timeStepSize=\"0.1\" \
         commonRoadVersion=\"2020a\" benchmarkID=\"ZAM_Test-1\">{body}</commonRoad>"
    )
}

fn two_cars() -> String {
    scenario(
        &(obstacle_xml(5, "car", -0.74, 20.0, 30, true)
            + &obstacle_xml(7, "truck", 0.3, 10.0, 20, false)),
    )
}

fn read_str(
    text: &str,
    ego: Option<u64>,
) -> Result<(mlcp_frame::TrajectoryFrame, Vec<String>), String> {
    let opts = ReadOptions {
        ego_id: ego,
        ..Default::default()
    };
    let (b, mut w) = parse(text, &opts)?;
    let (f, w2) = b.finish().map_err(|e| e.to_string())?;
    w.extend(w2);
    Ok((f, w))
}

fn err_of(text: &str) -> String {
    read_str(text, None).map(|_| ()).unwrap_err()
}

#[test]
fn obstacles_become_tracks_with_class_heading_and_velocity_along_it() {
    let (f, _) = read_str(&two_cars(), None).unwrap();
    assert_eq!(
        f.actor_classes(),
        vec![(5, ObjectClass::Car), (7, ObjectClass::Truck)]
    );
    assert_eq!(f.ego_id(), None);
    let car = f.track(5).unwrap();
    assert_eq!(car.len(), 30);
    assert!((car.t[29] - 2.9).abs() < 1e-12, "time = step × dt");
    let (s, c) = (-0.74f64).sin_cos();
    assert!((car.vx[3] - 20.0 * c).abs() < 1e-9 && (car.vy[3] - 20.0 * s).abs() < 1e-9);
    assert!((car.yaw[3] + 0.74).abs() < 1e-12);
    assert_eq!((car.length[0], car.width[0]), (4.5, 1.8));
    // The truck has no accelerations in the file: derived from a constant velocity, ~0.
    let truck = f.track(7).unwrap();
    assert!(truck
        .ax
        .iter()
        .chain(truck.ay.iter())
        .all(|a| a.abs() < 1e-6));
}

#[test]
fn a_named_ego_is_the_ego_and_an_unknown_one_is_an_error() {
    let (f, _) = read_str(&two_cars(), Some(7)).unwrap();
    assert_eq!(f.ego_id(), Some(7));
    let e = read_str(&two_cars(), Some(9)).unwrap_err();
    assert!(
        e.contains("--ego 9") && e.contains("no dynamic obstacle"),
        "{e}"
    );
}

#[test]
fn intervals_are_taken_at_their_midpoint() {
    let text = two_cars().replacen(
        "<velocity><exact>20</exact></velocity>",
        "<velocity><intervalStart>18</intervalStart><intervalEnd>23</intervalEnd></velocity>",
        1,
    );
    let (f, _) = read_str(&text, None).unwrap();
    let v0 = f.track(5).unwrap().vx[0].hypot(f.track(5).unwrap().vy[0]);
    assert!((v0 - 20.5).abs() < 1e-9, "{v0}");
    let bad = two_cars().replacen(
        "<velocity><exact>20</exact></velocity>",
        "<velocity><intervalStart>23</intervalStart><intervalEnd>18</intervalEnd></velocity>",
        1,
    );
    assert!(err_of(&bad).contains("empty"), "{}", err_of(&bad));
}

#[test]
fn other_shapes_occupancy_sets_and_static_obstacles_are_skipped_with_a_note() {
    let circle = obstacle_xml(8, "pedestrian", 0.0, 1.0, 5, true).replace(
        "<rectangle><length>4.5</length><width>1.8</width></rectangle>",
        "<circle><radius>0.4</radius></circle>",
    );
    let stat = "<staticObstacle id=\"9\"><type>parkedVehicle</type></staticObstacle>";
    let (f, w) = read_str(
        &scenario(&(obstacle_xml(5, "bus", 0.0, 9.0, 5, true) + &circle + stat)),
        None,
    )
    .unwrap();
    assert_eq!(f.actor_ids(), vec![5]);
    assert!(
        w.iter()
            .any(|m| m.contains("obstacle 8 skipped") && m.contains("circle")),
        "{w:?}"
    );
    assert!(w.iter().any(|m| m.contains("1 static obstacle")), "{w:?}");
    let only_circle = scenario(&circle);
    assert!(err_of(&only_circle).contains("nothing to read"));
}

#[test]
fn bad_files_are_errors_that_say_what_is_wrong() {
    let good = two_cars();
    let cases: Vec<(String, &str)> = vec![
        ("t,actor_id\n1,2\n".into(), "not well-formed XML"),
        (good[..good.len() / 2].to_string(), "not well-formed XML"),
        (good.replace("timeStepSize=\"0.1\" ", ""), "no timeStepSize"),
        (
            good.replace("timeStepSize=\"0.1\"", "timeStepSize=\"-1\""),
            "timeStepSize `-1`",
        ),
        (
            good.replace("<x>10</x>", "<x>NaN</x>"),
            "not a finite number",
        ),
        (
            good.replacen("<time><exact>3</exact></time>", "", 1),
            "trajectory state 3: no <time>",
        ),
        (
            good.replacen("<exact>3</exact></time>", "<exact>1</exact></time>", 1),
            "not after the previous",
        ),
        (good.replace("2020a", "2017a"), "2017a is not supported"),
        (
            good.replace("<commonRoad ", "<scenario ")
                .replace("</commonRoad>", "</scenario>"),
            "root element is <scenario>",
        ),
    ];
    for (text, want) in cases {
        let e = err_of(&text);
        assert!(e.contains(want), "want `{want}` in `{e}`");
    }
}

#[test]
fn detection_finds_the_root_element_after_the_prolog() {
    assert!(crate::detect::is_commonroad(two_cars().as_bytes()));
    let commented = format!("\u{feff}<!-- exported -->\n{}", two_cars());
    assert!(crate::detect::is_commonroad(commented.as_bytes()));
    assert!(!crate::detect::is_commonroad(
        b"<?xml version='1.0'?><osm/>"
    ));
    assert!(!crate::detect::is_commonroad(b"<commonRoadX/>"));
}

/// The 2018 format of the same two cars: `<obstacle>` elements with a `<role>`.
fn two_cars_2018() -> String {
    two_cars()
        .replace("commonRoadVersion=\"2020a\"", "commonRoadVersion=\"2018b\"")
        .replace(
            "<dynamicObstacle id=\"5\">",
            "<obstacle id=\"5\"><role>dynamic</role>",
        )
        .replace(
            "<dynamicObstacle id=\"7\">",
            "<obstacle id=\"7\"><role>dynamic</role>",
        )
        .replace("</dynamicObstacle>", "</obstacle>")
}

#[test]
fn the_2018_format_reads_like_2020a_and_its_roles_are_checked() {
    let (new, _) = read_str(&two_cars(), None).unwrap();
    let (old, warnings) = read_str(&two_cars_2018(), None).unwrap();
    assert!(warnings.is_empty(), "{warnings:?}");
    assert_eq!(new.len(), old.len());
    assert_eq!(new.actor_ids(), old.actor_ids());
    let (a, b) = (new.track(5).unwrap(), old.track(5).unwrap());
    assert_eq!((a.x, a.y, a.yaw, a.vx), (b.x, b.y, b.yaw, b.vx));
    // A static obstacle is skipped with a note; an unknown role is skipped and named.
    let text = two_cars_2018().replace(
        "<obstacle id=\"7\"><role>dynamic</role>",
        "<obstacle id=\"7\"><role>parked</role>",
    );
    let (f, warnings) = read_str(&text, None).unwrap();
    assert_eq!(f.actor_ids(), vec![5]);
    assert!(warnings
        .iter()
        .any(|w| w.contains("obstacle 7") && w.contains("parked")));
    // 2020a elements in a 2018 file are not obstacles of that format.
    let mixed = two_cars().replace("commonRoadVersion=\"2020a\"", "commonRoadVersion=\"2018a\"");
    assert!(
        err_of(&mixed).contains("no dynamic obstacle"),
        "{}",
        err_of(&mixed)
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    /// A scenario cut anywhere before its end is never a panic and always an error.
    #[test]
    fn truncated_scenarios_are_errors(cut in 0.0f64..1.0) {
        let text = if cut < 0.5 { two_cars() } else { two_cars_2018() };
        let end = text.rfind("</commonRoad>").unwrap();
        let at = (cut * end as f64) as usize;
        let at = (0..=at).rev().find(|&i| text.is_char_boundary(i)).unwrap();
        prop_assert!(read_str(&text[..at], None).is_err());
    }

    /// Bytes overwritten anywhere are never a panic (an error, or a file that still parses).
    #[test]
    fn mangled_scenarios_never_panic(edits in prop::collection::vec((0.0f64..1.0, any::<u8>()), 1..8)) {
        let mut bytes = two_cars().into_bytes();
        let n = bytes.len();
        for (pos, b) in edits {
            let i = (pos * n as f64) as usize;
            bytes[i.min(n - 1)] = b;
        }
        let text = String::from_utf8_lossy(&bytes);
        let _ = read_str(&text, None);
    }
}
