//! A [`PlanarChain`] and a motion of it in OpenSim's formats, so that OpenSim (its GUI, its
//! inverse dynamics, Moco) reads what predyn solved.
//!
//! * [`model_osim`]: the chain as an OpenSim 4 model (`.osim`). Each DH frame becomes a body
//!   named after the first [`Body`] on it (a massless `frame{k}` when it has none): a
//!   `PinJoint` from the previous frame's body for a revolute row, a `WeldJoint` for a fixed
//!   row. Every further body on a frame (a head on a trunk) is its own body, welded to the
//!   frame's. Masses, centres of mass and inertias are the chain's; gravity is `−g ŷ`.
//! * [`motion_mot`], [`states_sto`], [`accelerations_sto`], [`torques_sto`]: a [`Motion`] in
//!   OpenSim's storage format (a header closed by `endheader`, then a tab-separated table
//!   whose first column is `time`), columns named by the model's coordinates.
//!
//! # Conventions
//!
//! OpenSim's body frames keep z out of the plane; the x axis of body k is the x axis of DH
//! frame k, so a centre of mass at `com` on the frame's x axis is at `(com, 0, 0)`. A joint
//! behind an odd number of π twists turns clockwise in the base frame (`z_sign = −1`, the
//! lifting hip: φ3 = φ2 − q3): its joint frames are turned over about x, so that the pin's
//! positive rotation is about −z and OpenSim's coordinate *is* predyn's q, its generalised
//! force predyn's τ, without a sign anywhere else. A body's inertia about z is the chain's;
//! about x and y (which a planar motion never excites) the same value, the smallest that
//! keeps the tensor physical. A [`LoadModel::QuasiStatic`] body (weight only, no inertia)
//! is a massless body with a `PrescribedForce` of its weight at its centre of mass: the
//! joint moments of OpenSim's inverse dynamics are then predyn's.

use super::{Body, Joint, LoadModel, PlanarChain};
use std::f64::consts::PI;
use std::fmt::Write as _;

/// One joint of the exported model, in the order of q.
#[derive(Clone, Debug, PartialEq)]
pub struct Coordinate {
    /// Name of the OpenSim joint (e.g. `ankle`).
    pub joint: String,
    /// Name of its coordinate: the column of the motion files (e.g. `ankle_angle`).
    pub name: String,
    /// Range (rad), as predyn's bounds on q.
    pub range: (f64, f64),
    /// The model's default value (rad): the posture OpenSim shows it in before a motion.
    pub default: f64,
}

/// A motion of the chain at instants `time`: one row of q, q̇, q̈ (rad, rad/s, rad/s²) and
/// the joint moments τ (N·m) per instant.
#[derive(Clone, Debug, PartialEq)]
pub struct Motion {
    pub time: Vec<f64>,
    pub q: Vec<Vec<f64>>,
    pub qd: Vec<Vec<f64>>,
    pub qdd: Vec<Vec<f64>>,
    pub tau: Vec<Vec<f64>>,
}

/// Why a model or motion cannot be exported.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ExportError {
    #[error("{got} coordinates given for a chain with {dof} joints")]
    Coordinates { got: usize, dof: usize },
    #[error("OpenSim name `{name}` is not a valid name (letters, digits and _ only)")]
    Name { name: String },
    #[error("OpenSim name `{name}` is given to two components")]
    Duplicate { name: String },
    #[error("coordinate `{name}`: {what} = {value} is not a finite number")]
    Value {
        name: String,
        what: &'static str,
        value: f64,
    },
    #[error("motion: {what} has {got} rows, time has {rows}")]
    Rows {
        what: &'static str,
        got: usize,
        rows: usize,
    },
    #[error("motion: {what} at t = {time} has {got} values, the chain has {dof} joints")]
    Width {
        what: &'static str,
        time: f64,
        got: usize,
        dof: usize,
    },
    #[error("motion: {what} at t = {time} is not finite")]
    NotFinite { what: &'static str, time: f64 },
    #[error("motion: time does not increase at row {row} (t = {time})")]
    Time { row: usize, time: f64 },
}

/// An OpenSim component name from a predyn name: spaces and punctuation become `_`.
pub fn osim_name(name: &str) -> String {
    name.chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect()
}

fn valid_name(name: &str) -> Result<(), ExportError> {
    let ok = !name.is_empty()
        && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
        && !name.starts_with(|c: char| c.is_ascii_digit());
    if ok {
        Ok(())
    } else {
        Err(ExportError::Name { name: name.into() })
    }
}

/// The OpenSim bodies of a chain: per DH frame, its body's name (and which chain bodies it
/// carries), and the extra bodies welded to a frame's body.
struct Layout {
    /// `frame_body[k]`: name of frame k's body (k ≥ 1) and the chain body it is, if any.
    frame_body: Vec<(String, Option<usize>)>,
    /// `(chain body index, name)` of bodies welded to their frame's body.
    extra: Vec<(usize, String)>,
}

fn layout(chain: &PlanarChain) -> Result<Layout, ExportError> {
    let mut frame_body = vec![("ground".to_string(), None)];
    let mut first_on = vec![None; chain.n_frames() + 1];
    for (b, body) in chain.bodies().iter().enumerate() {
        first_on[body.frame].get_or_insert(b);
    }
    for (k, first) in first_on.iter().enumerate().skip(1) {
        let name = match first {
            Some(b) => osim_name(&chain.bodies()[*b].name),
            None => format!("frame{k}"),
        };
        frame_body.push((name, *first));
    }
    let extra: Vec<(usize, String)> = chain
        .bodies()
        .iter()
        .enumerate()
        .filter(|(b, body)| first_on[body.frame] != Some(*b))
        .map(|(b, body)| (b, osim_name(&body.name)))
        .collect();
    let mut seen: Vec<&str> = Vec::new();
    for name in frame_body
        .iter()
        .map(|(n, _)| n.as_str())
        .chain(extra.iter().map(|(_, n)| n.as_str()))
    {
        valid_name(name)?;
        if seen.contains(&name) {
            return Err(ExportError::Duplicate { name: name.into() });
        }
        seen.push(name);
    }
    Ok(Layout { frame_body, extra })
}

fn v3(v: [f64; 3]) -> String {
    format!("{} {} {}", v[0], v[1], v[2])
}

/// A `PhysicalOffsetFrame` on `parent` (a socket path).
fn offset_frame(name: &str, parent: &str, translation: [f64; 3], orientation: [f64; 3]) -> String {
    format!(
        "<PhysicalOffsetFrame name=\"{name}\"><socket_parent>{parent}</socket_parent>\
         <translation>{}</translation><orientation>{}</orientation></PhysicalOffsetFrame>",
        v3(translation),
        v3(orientation)
    )
}

/// One OpenSim body: its mass properties (a quasi-static body's are zero) and, for display
/// only, a brick along its segment (`length` > 0) or a sphere of water's density at its
/// centre of mass.
fn body_xml(name: &str, body: Option<&Body>, length: f64) -> String {
    let (mass, com, inertia) = match body {
        Some(b) if b.load == LoadModel::Dynamic => (b.mass, b.com, b.inertia),
        Some(b) => (0.0, b.com, 0.0),
        None => (0.0, 0.0, 0.0),
    };
    let (center, shape) = if length > 0.0 {
        (
            [length / 2.0, 0.0, 0.0],
            format!(
                "<Brick name=\"{name}_shape\"><socket_frame>..</socket_frame>\
                 <half_lengths>{} 0.02 0.02</half_lengths></Brick>",
                length / 2.0
            ),
        )
    } else {
        let m = body.map_or(0.0, |b| b.mass).max(0.1);
        let radius = (3.0 * m / (4.0 * PI * 1000.0)).cbrt();
        (
            [com, 0.0, 0.0],
            format!(
                "<Sphere name=\"{name}_shape\"><socket_frame>..</socket_frame>\
                 <radius>{radius}</radius></Sphere>"
            ),
        )
    };
    let display = offset_frame(&format!("{name}_display"), "..", center, [0.0; 3]).replace(
        "</PhysicalOffsetFrame>",
        &format!("<attached_geometry>{shape}</attached_geometry></PhysicalOffsetFrame>"),
    );
    format!(
        "<Body name=\"{name}\"><components>{display}</components><mass>{mass}</mass>\
         <mass_center>{com} 0 0</mass_center><inertia>{inertia} {inertia} {inertia} 0 0 0</inertia></Body>\n"
    )
}

/// A joint from `parent` to `child` (body names), the parent's joint frame at
/// `translation`/`orientation`, the child's at `child_orientation` on the child's origin.
fn joint_xml(
    kind: &str,
    name: &str,
    parent: &str,
    child: &str,
    frames: ([f64; 3], [f64; 3], [f64; 3]),
    coordinate: Option<&Coordinate>,
) -> String {
    let path = |b: &str| {
        if b == "ground" {
            "/ground".to_string()
        } else {
            format!("/bodyset/{b}")
        }
    };
    let coordinates = coordinate.map_or(String::new(), |c| {
        format!(
            "<coordinates><Coordinate name=\"{}\"><default_value>{}</default_value>\
             <range>{} {}</range><clamped>false</clamped></Coordinate></coordinates>",
            c.name, c.default, c.range.0, c.range.1
        )
    });
    let (translation, orientation, child_orientation) = frames;
    format!(
        "<{kind} name=\"{name}\"><socket_parent_frame>{parent}_offset</socket_parent_frame>\
         <socket_child_frame>{child}_offset</socket_child_frame>{coordinates}<frames>{}{}</frames></{kind}>\n",
        offset_frame(
            &format!("{parent}_offset"),
            &path(parent),
            translation,
            orientation
        ),
        offset_frame(
            &format!("{child}_offset"),
            &path(child),
            [0.0; 3],
            child_orientation
        ),
    )
}

/// `weight` of a quasi-static body as a force on `body` (its OpenSim body) at `com`.
fn weight_xml(name: &str, body: &str, com: f64, weight: f64) -> String {
    let constants = |v: [f64; 3]| {
        v.iter()
            .map(|x| format!("<Constant><value>{x}</value></Constant>"))
            .collect::<String>()
    };
    format!(
        "<PrescribedForce name=\"{name}_weight\"><socket_frame>/bodyset/{body}</socket_frame>\
         <pointIsGlobal>false</pointIsGlobal><forceIsGlobal>true</forceIsGlobal>\
         <FunctionSet name=\"forceFunctions\"><objects>{}</objects></FunctionSet>\
         <FunctionSet name=\"pointFunctions\"><objects>{}</objects></FunctionSet></PrescribedForce>\n",
        constants([0.0, -weight, 0.0]),
        constants([com, 0.0, 0.0])
    )
}

/// Checks the coordinates against the chain: one per joint, valid distinct names, finite
/// values.
fn check_coordinates(chain: &PlanarChain, coordinates: &[Coordinate]) -> Result<(), ExportError> {
    if coordinates.len() != chain.dof() {
        return Err(ExportError::Coordinates {
            got: coordinates.len(),
            dof: chain.dof(),
        });
    }
    let mut seen: Vec<&str> = Vec::new();
    for c in coordinates {
        for name in [c.joint.as_str(), c.name.as_str()] {
            valid_name(name)?;
            if seen.contains(&name) {
                return Err(ExportError::Duplicate { name: name.into() });
            }
            seen.push(name);
        }
        for (what, value) in [
            ("range min", c.range.0),
            ("range max", c.range.1),
            ("default", c.default),
        ] {
            if !value.is_finite() {
                return Err(ExportError::Value {
                    name: c.name.clone(),
                    what,
                    value,
                });
            }
        }
    }
    Ok(())
}

/// The chain as an OpenSim 4 model document named `name`, with `coordinates` (one per
/// joint, in the order of q) naming its pin joints.
pub fn model_osim(
    chain: &PlanarChain,
    name: &str,
    coordinates: &[Coordinate],
) -> Result<String, ExportError> {
    valid_name(name)?;
    check_coordinates(chain, coordinates)?;
    let lay = layout(chain)?;
    let rows = chain.rows();
    let (mut bodies, mut joints, mut forces) = (String::new(), String::new(), String::new());
    for k in 1..=chain.n_frames() {
        let (body_name, first) = &lay.frame_body[k];
        let length = rows.get(k).map_or(0.0, |r| r.a);
        bodies.push_str(&body_xml(
            body_name,
            first.map(|b| &chain.bodies()[b]),
            length,
        ));
        let row = rows[k - 1];
        let s = chain.z_sign(k);
        // The child's x axis is the parent's turned by s·θ about z; with s = −1 both joint
        // frames are turned over about x (conjugating a rotation about z by that flip
        // reverses it), so that a positive q still turns the pin positively.
        let flip = if s < 0.0 { PI } else { 0.0 };
        let translation = [row.a, 0.0, s * row.d];
        let parent = &lay.frame_body[k - 1].0;
        match row.joint {
            Joint::Revolute => {
                let j = chain.joint_of_row[k - 1].expect("a revolute row has a joint");
                let c = &coordinates[j];
                joints.push_str(&joint_xml(
                    "PinJoint",
                    &c.joint,
                    parent,
                    body_name,
                    (translation, [flip, 0.0, row.theta_offset], [flip, 0.0, 0.0]),
                    Some(c),
                ));
            }
            Joint::Fixed => joints.push_str(&joint_xml(
                "WeldJoint",
                &format!("{body_name}_weld"),
                parent,
                body_name,
                (translation, [0.0, 0.0, s * row.theta_offset], [0.0; 3]),
                None,
            )),
        }
    }
    for (b, name) in &lay.extra {
        let body = &chain.bodies()[*b];
        bodies.push_str(&body_xml(name, Some(body), 0.0));
        let frame_body = &lay.frame_body[body.frame].0;
        joints.push_str(&joint_xml(
            "WeldJoint",
            &format!("{name}_weld"),
            frame_body,
            name,
            ([0.0; 3], [0.0; 3], [0.0; 3]),
            None,
        ));
    }
    for (b, body) in chain.bodies().iter().enumerate() {
        if body.load == LoadModel::QuasiStatic {
            let on = match lay.extra.iter().find(|(e, _)| *e == b) {
                Some((_, n)) => n,
                None => &lay.frame_body[body.frame].0,
            };
            let w = weight_xml(
                &osim_name(&body.name),
                on,
                body.com,
                body.mass * chain.gravity(),
            );
            forces.push_str(&w);
        }
    }
    let mut out = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\" ?>\n");
    let _ = write!(
        out,
        "<OpenSimDocument Version=\"40000\">\n<Model name=\"{name}\">\n\
         <credits>exported by predyn from a planar DH chain</credits>\n\
         <length_units>meters</length_units>\n<force_units>N</force_units>\n\
         <gravity>0 {} 0</gravity>\n<Ground name=\"ground\" />\n",
        -chain.gravity()
    );
    for (set, kind, items) in [
        ("BodySet", "bodyset", &bodies),
        ("JointSet", "jointset", &joints),
        ("ForceSet", "forceset", &forces),
    ] {
        let _ = writeln!(
            out,
            "<{set} name=\"{kind}\"><objects>\n{items}</objects></{set}>"
        );
    }
    out.push_str("</Model>\n</OpenSimDocument>\n");
    Ok(out)
}

impl Motion {
    /// Checks that every row has one value per joint, all finite, and that time is finite and
    /// increases.
    pub fn check(&self, dof: usize) -> Result<(), ExportError> {
        let rows = self.time.len();
        for (what, v) in [
            ("q", &self.q),
            ("qd", &self.qd),
            ("qdd", &self.qdd),
            ("tau", &self.tau),
        ] {
            if v.len() != rows {
                return Err(ExportError::Rows {
                    what,
                    got: v.len(),
                    rows,
                });
            }
            for (row, &time) in v.iter().zip(&self.time) {
                if row.len() != dof {
                    return Err(ExportError::Width {
                        what,
                        time,
                        got: row.len(),
                        dof,
                    });
                }
                if !row.iter().all(|x| x.is_finite()) {
                    return Err(ExportError::NotFinite { what, time });
                }
            }
        }
        if let Some(&t) = self.time.iter().find(|t| !t.is_finite()) {
            return Err(ExportError::NotFinite {
                what: "time",
                time: t,
            });
        }
        for (row, w) in self.time.windows(2).enumerate() {
            if w[1] <= w[0] {
                return Err(ExportError::Time {
                    row: row + 1,
                    time: w[1],
                });
            }
        }
        Ok(())
    }
}

/// A storage file: the header (`name`, then `key=value` lines), `endheader`, the column
/// labels and one line per instant. Values are written in full precision (shortest
/// round-trip form), so that a reader gets predyn's numbers bit for bit.
fn storage(
    name: &str,
    in_degrees: bool,
    labels: &[String],
    time: &[f64],
    row: impl Fn(usize) -> Vec<f64>,
) -> String {
    let mut s = format!(
        "{name}\nversion=1\nnRows={}\nnColumns={}\ninDegrees={}\nendheader\ntime",
        time.len(),
        labels.len() + 1,
        if in_degrees { "yes" } else { "no" }
    );
    for l in labels {
        s.push('\t');
        s.push_str(l);
    }
    s.push('\n');
    for (i, t) in time.iter().enumerate() {
        let _ = write!(s, "{t:e}");
        for v in row(i) {
            let _ = write!(s, "\t{v:e}");
        }
        s.push('\n');
    }
    s
}

fn names(coordinates: &[Coordinate], suffix: &str) -> Vec<String> {
    coordinates
        .iter()
        .map(|c| format!("{}{suffix}", c.name))
        .collect()
}

/// The coordinates' values in degrees (`.mot`, what OpenSim's GUI loads as a motion).
pub fn motion_mot(coordinates: &[Coordinate], m: &Motion) -> String {
    storage("motion", true, &names(coordinates, ""), &m.time, |i| {
        m.q[i].iter().map(|v| v.to_degrees()).collect()
    })
}

/// The model's states (OpenSim 4 state paths `/jointset/J/C/value` and `/speed`) in
/// radians and rad/s: what OpenSim's `StatesTrajectory` reads.
pub fn states_sto(coordinates: &[Coordinate], m: &Motion) -> String {
    let mut labels = Vec::new();
    for c in coordinates {
        labels.push(format!("/jointset/{}/{}/value", c.joint, c.name));
        labels.push(format!("/jointset/{}/{}/speed", c.joint, c.name));
    }
    storage("states", false, &labels, &m.time, |i| {
        m.q[i]
            .iter()
            .zip(&m.qd[i])
            .flat_map(|(q, qd)| [*q, *qd])
            .collect()
    })
}

/// The coordinates' accelerations q̈ (rad/s²).
pub fn accelerations_sto(coordinates: &[Coordinate], m: &Motion) -> String {
    storage(
        "accelerations",
        false,
        &names(coordinates, ""),
        &m.time,
        |i| m.qdd[i].clone(),
    )
}

/// The joint moments τ (N·m), labelled `C_moment` as OpenSim's inverse-dynamics tool labels
/// its own.
pub fn torques_sto(coordinates: &[Coordinate], m: &Motion) -> String {
    storage(
        "torques",
        false,
        &names(coordinates, "_moment"),
        &m.time,
        |i| m.tau[i].clone(),
    )
}

/// Where predyn puts the model at each instant of the motion, for a reader to check its
/// own kinematics against: the origin of every frame's body (`B_x`, `B_y`, m) and the
/// centre of mass of the bodies with mass in the model (`com_x`, `com_y`; quasi-static
/// loads are weights there, not masses), with their total mass in the header
/// (`total_mass=`, kg).
pub fn positions_sto(chain: &PlanarChain, m: &Motion) -> Result<String, ExportError> {
    let lay = layout(chain)?;
    let mut labels = Vec::new();
    for (name, _) in &lay.frame_body[1..] {
        labels.push(format!("{name}_x"));
        labels.push(format!("{name}_y"));
    }
    labels.extend(["com_x".to_string(), "com_y".to_string()]);
    let dynamic = |b: &Body| b.load == LoadModel::Dynamic;
    let has_mass = chain.bodies().iter().any(|b| dynamic(b) && b.mass > 0.0);
    let total: f64 = chain
        .bodies()
        .iter()
        .filter(|b| dynamic(b))
        .map(|b| b.mass)
        .sum();
    let s = storage("positions", false, &labels, &m.time, |i| {
        let frames = chain.frames(&m.q[i]);
        let mut row: Vec<f64> = frames[1..].iter().flat_map(|f| f.origin).collect();
        let com = if has_mass {
            chain.com_of(&m.q[i], dynamic)
        } else {
            [f64::NAN; 2]
        };
        row.extend(com);
        row
    });
    Ok(s.replacen("endheader", &format!("total_mass={total}\nendheader"), 1))
}

/// Every file of the export, `(file name, contents)`: `model.osim`, `motion.mot`,
/// `states.sto`, `accelerations.sto`, `torques.sto` and `positions.sto`.
pub fn files(
    chain: &PlanarChain,
    name: &str,
    coordinates: &[Coordinate],
    motion: &Motion,
) -> Result<Vec<(String, String)>, ExportError> {
    motion.check(chain.dof())?;
    Ok(vec![
        ("model.osim".into(), model_osim(chain, name, coordinates)?),
        ("motion.mot".into(), motion_mot(coordinates, motion)),
        ("states.sto".into(), states_sto(coordinates, motion)),
        (
            "accelerations.sto".into(),
            accelerations_sto(coordinates, motion),
        ),
        ("torques.sto".into(), torques_sto(coordinates, motion)),
        ("positions.sto".into(), positions_sto(chain, motion)?),
    ])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::multibody::DhRow;

    /// A chain with a π twist (its second joint turns clockwise), a fixed tool frame, an
    /// extra body on a frame and a weight-only load.
    fn chain() -> PlanarChain {
        PlanarChain::new(
            vec![
                DhRow::revolute(0.0, 0.0, 0.0, 0.3),
                DhRow::revolute(PI, 0.8, 0.1, -0.2),
                DhRow::fixed(0.0, 0.5, 0.0, 0.4),
            ],
            vec![
                Body::new("upper arm", 1, 2.0, 0.4, 0.1),
                Body::new("lower", 2, 1.5, 0.2, 0.05),
                Body::new("lamp", 2, 0.5, 0.6, 0.01),
                Body::point_mass("load", 3, 0.1, 3.0).quasi_static(),
            ],
            9.81,
        )
        .unwrap()
    }

    fn coords() -> Vec<Coordinate> {
        ["shoulder", "elbow"]
            .iter()
            .map(|j| Coordinate {
                joint: j.to_string(),
                name: format!("{j}_angle"),
                range: (-1.0, 2.0),
                default: 0.5,
            })
            .collect()
    }

    /// The text of every `<tag>…</tag>` in `xml`, in order.
    fn all<'a>(xml: &'a str, tag: &str) -> Vec<&'a str> {
        let (open, close) = (format!("<{tag}>"), format!("</{tag}>"));
        xml.split(open.as_str())
            .skip(1)
            .map(|s| &s[..s.find(close.as_str()).unwrap()])
            .collect()
    }

    fn nums(s: &str) -> Vec<f64> {
        s.split_whitespace().map(|v| v.parse().unwrap()).collect()
    }

    type M3 = [[f64; 3]; 3];
    fn mul(a: &M3, b: &M3) -> M3 {
        let mut m = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                m[i][j] = (0..3).map(|k| a[i][k] * b[k][j]).sum();
            }
        }
        m
    }
    fn rot(axis: usize, a: f64) -> M3 {
        let (s, c) = a.sin_cos();
        let (i, j) = ((axis + 1) % 3, (axis + 2) % 3);
        let mut m = [[0.0; 3]; 3];
        m[axis][axis] = 1.0;
        m[i][i] = c;
        m[j][j] = c;
        m[i][j] = -s;
        m[j][i] = s;
        m
    }
    fn transpose(a: &M3) -> M3 {
        let mut m = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                m[i][j] = a[j][i];
            }
        }
        m
    }
    /// OpenSim's body-fixed x-y-z orientation.
    fn xyz(o: &[f64]) -> M3 {
        mul(&mul(&rot(0, o[0]), &rot(1, o[1])), &rot(2, o[2]))
    }

    /// The exported joints, composed as OpenSim composes them (child = parent · offset ·
    /// R_z(q) · child offset⁻¹), put every frame's body where the chain puts its frame, and
    /// its x axis along the frame's.
    #[test]
    fn the_model_poses_its_bodies_as_the_chain_does() {
        let ch = chain();
        let xml = model_osim(&ch, "test", &coords()).unwrap();
        let q = [0.7, -0.4];
        let mut pose: Vec<(String, M3, [f64; 3])> = vec![("ground".into(), rot(2, 0.0), [0.0; 3])];
        let joints: Vec<&str> = xml
            .split("Joint name=\"")
            .skip(1)
            .map(|s| &s[..s.find("</frames>").unwrap()])
            .collect();
        assert_eq!(joints.len(), 4, "two pins and two welds: {xml}");
        for (k, j) in joints.iter().enumerate() {
            let parents = all(j, "socket_parent");
            let (t, o) = (all(j, "translation"), all(j, "orientation"));
            let parent = parents[0]
                .trim_start_matches("/bodyset/")
                .trim_start_matches('/');
            let child = parents[1].trim_start_matches("/bodyset/").to_string();
            let (_, rp, pp) = pose.iter().find(|(n, ..)| n == parent).unwrap().clone();
            let angle = if k < 2 { q[k] } else { 0.0 };
            let r = mul(
                &mul(&mul(&rp, &xyz(&nums(o[0]))), &rot(2, angle)),
                &transpose(&xyz(&nums(o[1]))),
            );
            let tr = nums(t[0]);
            let p: Vec<f64> = (0..3)
                .map(|i| pp[i] + (0..3).map(|c| rp[i][c] * tr[c]).sum::<f64>())
                .collect();
            pose.push((child, r, [p[0], p[1], p[2]]));
        }
        let frames = ch.frames(&q);
        for (k, name) in ["upper_arm", "lower", "load"].iter().enumerate() {
            let (_, r, p) = pose.iter().find(|(n, ..)| n == name).unwrap();
            let f = &frames[k + 1];
            let expect = [f.origin[0], f.origin[1], f.phi.cos(), f.phi.sin()];
            let got = [p[0], p[1], r[0][0], r[1][0]];
            for (g, e) in got.iter().zip(expect) {
                assert!((g - e).abs() < 1e-12, "{name}: {got:?} vs {expect:?}");
            }
            assert!(
                (r[2][2] - 1.0).abs() < 1e-12,
                "{name} keeps z out of the plane"
            );
        }
        // The lamp rides on the lower arm's frame.
        let lamp = pose.iter().find(|(n, ..)| n == "lamp").unwrap();
        let lower = pose.iter().find(|(n, ..)| n == "lower").unwrap();
        assert_eq!((lamp.1, lamp.2), (lower.1, lower.2));
    }

    #[test]
    fn masses_coordinates_and_the_weight_of_a_quasi_static_load() {
        let xml = model_osim(&chain(), "test", &coords()).unwrap();
        let masses: Vec<f64> = all(&xml, "mass")
            .iter()
            .map(|m| m.parse().unwrap())
            .collect();
        // Frame bodies first (the load is massless: a weight), then the lamp.
        assert_eq!(masses, [2.0, 1.5, 0.0, 0.5]);
        assert_eq!(all(&xml, "mass_center")[1], "0.2 0 0");
        assert_eq!(all(&xml, "inertia")[0], "0.1 0.1 0.1 0 0 0");
        assert_eq!(all(&xml, "range"), ["-1 2", "-1 2"]);
        assert!(xml.contains("<Coordinate name=\"elbow_angle\">"));
        assert!(xml.contains("<gravity>0 -9.81 0</gravity>"));
        let weight = &xml[xml.find("<PrescribedForce name=\"load_weight\">").unwrap()..];
        assert!(weight.contains("<socket_frame>/bodyset/load</socket_frame>"));
        let values: Vec<f64> = all(weight, "value")
            .iter()
            .map(|v| v.parse().unwrap())
            .collect();
        assert_eq!(values, [0.0, -3.0 * 9.81, 0.0, 0.1, 0.0, 0.0]);
    }

    #[test]
    fn bad_names_and_counts_are_errors() {
        let ch = chain();
        assert_eq!(
            model_osim(&ch, "test", &coords()[..1]),
            Err(ExportError::Coordinates { got: 1, dof: 2 })
        );
        let mut c = coords();
        c[1].name = "shoulder_angle".into();
        assert!(matches!(
            model_osim(&ch, "test", &c),
            Err(ExportError::Duplicate { .. })
        ));
        c[1].name = "2nd".into();
        assert!(matches!(
            model_osim(&ch, "test", &c),
            Err(ExportError::Name { .. })
        ));
        let mut c = coords();
        c[0].range.1 = f64::NAN;
        assert!(matches!(
            model_osim(&ch, "test", &c),
            Err(ExportError::Value { .. })
        ));
        assert_eq!(osim_name("upper arm"), "upper_arm");
    }

    fn motion() -> Motion {
        Motion {
            time: vec![0.0, 0.5, 1.25],
            q: vec![vec![0.1, -0.2], vec![PI / 3.0, 1e-300], vec![0.3, 0.4]],
            qd: vec![vec![1.0, 2.0]; 3],
            qdd: vec![vec![-3.0, 0.5]; 3],
            tau: vec![vec![12.5, -7.0 / 3.0]; 3],
        }
    }

    /// Header, `endheader`, the labels and the rows of a storage file, its values parsed.
    fn read(text: &str) -> (Vec<String>, Vec<String>, Vec<Vec<f64>>) {
        let (head, body) = text.split_once("endheader\n").expect("an endheader line");
        let mut lines = body.lines();
        let labels = lines
            .next()
            .unwrap()
            .split('\t')
            .map(String::from)
            .collect();
        let rows = lines
            .map(|l| l.split('\t').map(|v| v.parse().unwrap()).collect())
            .collect();
        (head.lines().map(String::from).collect(), labels, rows)
    }

    #[test]
    fn storage_files_hold_the_motion_exactly() {
        let (c, m) = (coords(), motion());
        let (head, labels, rows) = read(&states_sto(&c, &m));
        assert_eq!(
            head,
            [
                "states",
                "version=1",
                "nRows=3",
                "nColumns=5",
                "inDegrees=no"
            ]
        );
        assert_eq!(
            labels[..3],
            [
                "time",
                "/jointset/shoulder/shoulder_angle/value",
                "/jointset/shoulder/shoulder_angle/speed"
            ]
        );
        assert_eq!(rows[1], [0.5, PI / 3.0, 1.0, 1e-300, 2.0]);
        let (head, labels, rows) = read(&motion_mot(&c, &m));
        assert!(head.contains(&"inDegrees=yes".to_string()));
        assert_eq!(labels, ["time", "shoulder_angle", "elbow_angle"]);
        assert!((rows[1][1] - 60.0).abs() < 1e-12);
        let (_, labels, rows) = read(&torques_sto(&c, &m));
        assert_eq!(
            labels,
            ["time", "shoulder_angle_moment", "elbow_angle_moment"]
        );
        assert_eq!(rows[2], [1.25, 12.5, -7.0 / 3.0]);
        let (_, _, rows) = read(&accelerations_sto(&c, &m));
        assert_eq!(rows[0], [0.0, -3.0, 0.5]);
        let ch = chain();
        let (head, labels, rows) = read(&positions_sto(&ch, &m).unwrap());
        assert!(head.contains(&"total_mass=4".to_string()), "{head:?}");
        assert_eq!(labels[1..3], ["upper_arm_x", "upper_arm_y"]);
        let tip = ch.frames(&m.q[2])[3].origin;
        assert_eq!(rows[2][5..7], tip);
        let com = ch.com_of(&m.q[2], |b| b.load == LoadModel::Dynamic);
        assert_eq!(rows[2][7..9], com);
    }

    #[test]
    fn a_motion_that_does_not_fit_is_an_error() {
        let ch = chain();
        let mut m = motion();
        m.tau[1].pop();
        assert!(matches!(
            files(&ch, "test", &coords(), &m),
            Err(ExportError::Width { what: "tau", .. })
        ));
        let mut m = motion();
        m.time[2] = 0.5;
        assert_eq!(m.check(2), Err(ExportError::Time { row: 2, time: 0.5 }));
        let mut m = motion();
        m.qd[0][1] = f64::INFINITY;
        assert!(matches!(
            m.check(2),
            Err(ExportError::NotFinite { what: "qd", .. })
        ));
        let names: Vec<String> = files(&ch, "test", &coords(), &motion())
            .unwrap()
            .into_iter()
            .map(|(n, _)| n)
            .collect();
        assert_eq!(
            names,
            [
                "model.osim",
                "motion.mot",
                "states.sto",
                "accelerations.sto",
                "torques.sto",
                "positions.sto"
            ]
        );
    }
}
