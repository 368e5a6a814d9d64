//! CommonRoad scenarios (XML, `commonRoadVersion` 2018a, 2018b, 2020a and later): dynamic
//! obstacles with rectangle shapes read into the canonical frame.
//!
//! Conventions (see `shared/formats.md` § 4):
//! - one actor per `<dynamicObstacle>`, its `id` as the actor id and its `<type>` as the class
//!   (`car`, `truck`, `bus`, `motorcycle`, `bicycle`, `pedestrian`; `taxi`, `priorityVehicle`
//!   and `parkedVehicle` are cars; anything else is `unknown`);
//! - samples are the `<initialState>` followed by the `<trajectory>` states; the time is
//!   `step × timeStepSize` (t = 0 is time step 0, so a time here is the scenario's step × dt);
//! - the position is the box centre; `velocity` is the speed along `orientation`, so
//!   `vx = v cos θ`, `vy = v sin θ`; the yaw is `orientation`; a missing `acceleration` is derived
//!   from the velocities like any other source's (the file's own acceleration, a scalar along
//!   the heading, is used as `(a cos θ, a sin θ)` where it is given);
//! - a value given as `<intervalStart>`/`<intervalEnd>` (an uncertain state) is taken as the
//!   interval's midpoint;
//! - obstacles whose shape is not a centred rectangle (circles, polygons, shape groups, offset
//!   rectangles), obstacles with an occupancy set instead of a trajectory, and static obstacles
//!   are skipped, each with a note in the log's warnings;
//! - there is no ego: the planning problem's vehicle has no recorded trajectory. `--ego ID` names
//!   a dynamic obstacle as the ego; without it `scan` makes every vehicle the ego in turn, as for
//!   highD.
//!
//! In the 2018 formats (`commonRoadVersion` 2018a, 2018b) obstacles are `<obstacle>` elements
//! with a `<role>` (`dynamic` or `static`); their shapes and states are written as in 2020a and
//! are read the same way. Files of older formats (2017a) are rejected with a clear error.

mod xml;

#[cfg(test)]
mod tests;

use super::{IngestError, IngestErrorKind, Log, LogFormat, ReadOptions};
use mlcp_frame::{FrameBuilder, ObjectClass, RawSample, Role};
use roxmltree::{Document, Node};
use std::path::Path;
use xml::{child, f64_child, value_of, Problem};

/// The oldest `commonRoadVersion` this reader understands.
pub const OLDEST_VERSION: &str = "2018a";

/// Reads a CommonRoad scenario.
pub fn read(path: &Path, opts: &ReadOptions) -> Result<Log, IngestError> {
    let err = |m: String| IngestError::new(path, IngestErrorKind::CommonRoad(m));
    let bytes = std::fs::read(path).map_err(|e| IngestError::new(path, e))?;
    let text = std::str::from_utf8(&bytes)
        .map_err(|e| err(format!("the file is not UTF-8 text ({e})")))?;
    let (b, mut warnings) = parse(text, opts).map_err(err)?;
    let (frame, mut w2) = b.finish().map_err(|e| IngestError::new(path, e))?;
    warnings.append(&mut w2);
    Ok(Log::without_topics(
        path,
        LogFormat::CommonRoad,
        frame,
        warnings,
    ))
}

/// Parses scenario text into a frame builder and the reader's notes.
pub fn parse(text: &str, opts: &ReadOptions) -> Result<(FrameBuilder, Vec<String>), String> {
    let doc = Document::parse(text).map_err(|e| format!("not well-formed XML: {e}"))?;
    let root = doc.root_element();
    if root.tag_name().name() != "commonRoad" {
        return Err(format!(
            "not a CommonRoad scenario: the root element is <{}>, not <commonRoad>",
            root.tag_name().name()
        ));
    }
    let legacy = check_version(root)?;
    let dt = time_step_size(root)?;
    let mut b = FrameBuilder::new();
    let mut warnings = Vec::new();
    let mut found_ego = false;
    let mut n_static = 0usize;
    for node in root.children().filter(Node::is_element) {
        let tag = node.tag_name().name();
        let kind = match (tag, legacy) {
            ("dynamicObstacle", false) => "dynamic",
            ("staticObstacle", false) => "static",
            ("obstacle", true) => match child(node, "role").and_then(|r| r.text()).map(str::trim) {
                Some("dynamic") => "dynamic",
                Some("static") => "static",
                other => {
                    let id = node.attribute("id").unwrap_or("?");
                    warnings.push(format!(
                        "obstacle {id} skipped: its <role> is `{}`, not dynamic or static",
                        other.unwrap_or("")
                    ));
                    continue;
                }
            },
            _ => "",
        };
        match kind {
            "dynamic" => {
                let id = obstacle_id(node)?;
                let is_ego = opts.ego_id == Some(id);
                let role = if is_ego { Role::Ego } else { Role::Other };
                match obstacle(node, dt, role) {
                    Ok(samples) => {
                        found_ego |= is_ego;
                        samples.into_iter().for_each(|s| b.push(s))
                    }
                    Err(Problem::Skip(why)) => {
                        warnings.push(format!("dynamic obstacle {id} skipped: {why}"))
                    }
                    Err(Problem::Bad(why)) => return Err(format!("dynamic obstacle {id}: {why}")),
                }
            }
            "static" => n_static += 1,
            _ => {}
        }
    }
    if n_static > 0 {
        warnings.push(format!(
            "{n_static} static obstacle(s) skipped: the frame holds moving actors only"
        ));
    }
    if let (Some(ego), false) = (opts.ego_id, found_ego) {
        return Err(format!(
            "--ego {ego}: the scenario has no dynamic obstacle with id {ego} that is read \
             (a rectangle with a trajectory)"
        ));
    }
    if b.is_empty() {
        return Err(
            "no dynamic obstacle with a rectangle shape and a trajectory: nothing to read".into(),
        );
    }
    Ok((b, warnings))
}

/// Whether the file is of a 2018 format (`<obstacle>` elements with a `<role>`); rejects the
/// 2017 format and versions that are not `YYYYx`.
fn check_version(root: Node) -> Result<bool, String> {
    let v = root
        .attribute("commonRoadVersion")
        .ok_or("the <commonRoad> element has no commonRoadVersion attribute")?;
    let year: Option<u32> = v.get(..4).and_then(|y| y.parse().ok());
    match year {
        Some(y) if y >= 2020 => Ok(false),
        Some(2018) => Ok(true),
        Some(_) => Err(format!(
            "commonRoadVersion {v} is not supported (only {OLDEST_VERSION} and later; \
             convert older scenarios with commonroad-io)"
        )),
        None => Err(format!(
            "commonRoadVersion `{v}` is not a version (e.g. 2020a)"
        )),
    }
}

fn time_step_size(root: Node) -> Result<f64, String> {
    let s = root
        .attribute("timeStepSize")
        .ok_or("the <commonRoad> element has no timeStepSize attribute")?;
    match s.trim().parse::<f64>() {
        Ok(dt) if dt.is_finite() && dt > 0.0 => Ok(dt),
        _ => Err(format!("timeStepSize `{s}` is not a positive number")),
    }
}

fn obstacle_id(node: Node) -> Result<u64, String> {
    let id = node
        .attribute("id")
        .ok_or("a <dynamicObstacle> has no id attribute")?;
    id.trim()
        .parse()
        .map_err(|_| format!("obstacle id `{id}` is not a non-negative integer"))
}

/// The class of a CommonRoad obstacle type.
pub fn class_of(kind: &str) -> ObjectClass {
    match kind.trim() {
        "taxi" | "priorityVehicle" | "parkedVehicle" => ObjectClass::Car,
        other => ObjectClass::parse(other).unwrap_or(ObjectClass::Unknown),
    }
}

/// One obstacle's samples; `Problem::Skip` for shapes and predictions we do not read.
fn obstacle(node: Node, dt: f64, role: Role) -> Result<Vec<RawSample>, Problem> {
    let id = obstacle_id(node).map_err(Problem::Bad)?;
    let kind = child(node, "type").and_then(|n| n.text()).unwrap_or("");
    let class = class_of(kind);
    let (length, width) = rectangle(node)?;
    let initial = child(node, "initialState").ok_or(Problem::bad("no <initialState>"))?;
    let mut states = vec![initial];
    match child(node, "trajectory") {
        Some(tr) => states.extend(tr.children().filter(|n| n.has_tag_name("state"))),
        None if child(node, "occupancySet").is_some() => {
            return Err(Problem::Skip(
                "an occupancy set (set-based prediction), not a trajectory".into(),
            ))
        }
        None => {}
    }
    let mut out = Vec::with_capacity(states.len());
    let mut last_step = f64::NEG_INFINITY;
    for (k, st) in states.into_iter().enumerate() {
        let where_ = if k == 0 {
            "initial state".to_string()
        } else {
            format!("trajectory state {k}")
        };
        let s = state(st).map_err(|e| Problem::Bad(format!("{where_}: {e}")))?;
        if s.step <= last_step {
            return Err(Problem::Bad(format!(
                "{where_}: time step {} is not after the previous state's {}",
                s.step, last_step
            )));
        }
        last_step = s.step;
        let (sin, cos) = s.orientation.sin_cos();
        out.push(RawSample {
            t: s.step * dt,
            actor_id: id,
            role,
            x: s.x,
            y: s.y,
            yaw: Some(s.orientation),
            vx: s.velocity * cos,
            vy: s.velocity * sin,
            ax: s.acceleration.map(|a| a * cos),
            ay: s.acceleration.map(|a| a * sin),
            length,
            width,
            class,
        });
    }
    // Derived accelerations need every sample of a track to lack them, or none.
    if out.iter().any(|s| s.ax.is_none()) {
        out.iter_mut().for_each(|s| (s.ax, s.ay) = (None, None));
    }
    Ok(out)
}

/// The obstacle's box (length, width); shapes other than a centred rectangle are skipped.
fn rectangle(node: Node) -> Result<(f64, f64), Problem> {
    let shape = child(node, "shape").ok_or(Problem::bad("no <shape>"))?;
    let mut shapes = shape.children().filter(Node::is_element);
    let first = shapes.next().ok_or(Problem::bad("an empty <shape>"))?;
    if shapes.next().is_some() || first.tag_name().name() != "rectangle" {
        let names: Vec<&str> = shape
            .children()
            .filter(Node::is_element)
            .map(|n| n.tag_name().name())
            .collect();
        return Err(Problem::Skip(format!(
            "its shape is <{}>, not one rectangle",
            names.join("> <")
        )));
    }
    let l = f64_child(first, "length").map_err(Problem::Bad)?;
    let w = f64_child(first, "width").map_err(Problem::Bad)?;
    if !(l > 0.0 && w > 0.0) {
        return Err(Problem::Bad(format!(
            "rectangle {l} × {w} m is not a positive size"
        )));
    }
    let offset = child(first, "center")
        .map(|c| Ok::<_, String>((f64_child(c, "x")?, f64_child(c, "y")?)))
        .transpose()
        .map_err(Problem::Bad)?;
    let turned = child(first, "orientation")
        .map(|o| o.text().unwrap_or("").trim().parse::<f64>())
        .transpose()
        .map_err(|_| Problem::bad("the rectangle's <orientation> is not a number"))?;
    if offset.is_some_and(|(x, y)| x != 0.0 || y != 0.0) || turned.is_some_and(|o| o != 0.0) {
        return Err(Problem::Skip(
            "its rectangle is offset or turned from the obstacle's reference point".into(),
        ));
    }
    Ok((l, w))
}

/// One state's values, intervals taken at their midpoints.
struct State {
    step: f64,
    x: f64,
    y: f64,
    orientation: f64,
    velocity: f64,
    acceleration: Option<f64>,
}

fn state(node: Node) -> Result<State, String> {
    let need = |name: &str| {
        child(node, name)
            .ok_or_else(|| format!("no <{name}>"))
            .and_then(|n| value_of(n).map_err(|e| format!("<{name}>: {e}")))
    };
    let step = need("time")?;
    if step < 0.0 {
        return Err(format!("time step {step} is negative"));
    }
    let pos = child(node, "position").ok_or("no <position>")?;
    let point = child(pos, "point").ok_or(
        "the <position> is not a <point> (uncertain positions as shapes are not supported)",
    )?;
    let x = f64_child(point, "x").map_err(|e| format!("<position>: {e}"))?;
    let y = f64_child(point, "y").map_err(|e| format!("<position>: {e}"))?;
    let acceleration = child(node, "acceleration")
        .map(|n| value_of(n).map_err(|e| format!("<acceleration>: {e}")))
        .transpose()?;
    Ok(State {
        step,
        x,
        y,
        orientation: need("orientation")?,
        velocity: need("velocity")?,
        acceleration,
    })
}
