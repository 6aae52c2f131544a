//! Planar serial-chain multibody kinematics and dynamics, generic over the scalar.
//!
//! A chain is described the way biomechanics and robotics papers describe it: a modified
//! (Craig) Denavit–Hartenberg table, one row per frame, plus rigid bodies riding on the
//! frames. Everything is written once for any [`Scalar`], so the same code gives values with
//! `f64` and exact derivatives with dual numbers inside the optimiser.
//!
//! # Conventions
//!
//! * Frame 0 is the fixed base: x forward, y up, z out of the plane. Gravity acts along −y.
//! * Row `i` (1-based, `rows[i - 1]`) gives frame `i`:
//!   `T_{i−1,i} = RotX(α_{i−1}) · TransX(a_{i−1}) · RotZ(θ_i) · TransZ(d_i)`.
//!   The chain is planar, so every twist α must be 0 or π. A π twist turns the z axis
//!   over, so every later joint turns the other way in the base frame: each frame carries
//!   `z_sign = ±1` (its z axis is `z_sign · z₀`), and its absolute angle is
//!   `φ_i = φ_{i−1} + z_sign_i · θ_i`. With the lifting table this gives φ3 = φ2 − q3.
//! * `d_i` only shifts a frame along ±z, perpendicular to the plane; it appears in the 4×4
//!   transforms but changes nothing in the planar kinematics or dynamics.
//! * Joint torques are generalised forces: `τ_j` is the torque the proximal link applies to
//!   the distal one about the joint axis `z_sign · z₀`, positive in the direction of
//!   increasing `q_j`, so `Σ τ_j q̇_j` is the power delivered by the joints. In the base
//!   frame a positive `τ_j` is counter-clockwise when `z_sign = +1` and clockwise when
//!   `z_sign = −1` (after one π twist, e.g. the hip of the lifting chain).
//! * A [`Body`] sits on one frame, its centre of mass on that frame's x axis at distance
//!   `com` from the frame origin. A point mass is a body with zero inertia.
//!
//! # Example
//!
//! A double pendulum hanging from the base, second joint behind a π twist:
//!
//! ```
//! use predyn::multibody::{Body, DhRow, PlanarChain};
//! use std::f64::consts::PI;
//!
//! let chain = PlanarChain::new(
//!     vec![
//!         DhRow::revolute(0.0, 0.0, 0.0, 0.0),
//!         DhRow::revolute(PI, 1.0, 0.0, 0.0), // q2 turns clockwise in the base frame
//!         DhRow::fixed(0.0, 0.8, 0.0, 0.0),   // tool frame at the tip
//!     ],
//!     vec![
//!         Body::new("upper", 1, 2.0, 0.5, 0.1),
//!         Body::new("lower", 2, 1.0, 0.4, 0.05),
//!         Body::point_mass("load", 3, 0.0, 0.5).quasi_static(),
//!     ],
//!     9.81,
//! )
//! .unwrap();
//! let q = [-PI / 2.0, 0.3];
//! let tau = chain.inverse_dynamics(&q, &[0.0, 0.0], &[0.0, 0.0]);
//! let tip = chain.point(&q, 3, 0.0);
//! assert_eq!(tau.len(), 2);
//! assert!((tip[1] + 1.0 + 0.8 * 0.3_f64.cos()).abs() < 1e-12);
//! ```

use crate::scalar::{Scalar, c};

pub mod opensim;

/// Whether a row's θ is a joint variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Joint {
    /// θ_i = theta_offset + q_j, with j counting revolute rows in order.
    Revolute,
    /// θ_i = theta_offset: a rigid frame such as a tool or wrist frame.
    Fixed,
}

/// One row of a modified (Craig) DH table: `(α_{i−1}, a_{i−1}, d_i, θ_i)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DhRow {
    /// Twist α_{i−1} about the previous x axis (rad); 0 or π for a planar chain.
    pub alpha: f64,
    /// Length a_{i−1} along the previous x axis (m).
    pub a: f64,
    /// Offset d_i along the new z axis (m), out of the plane.
    pub d: f64,
    /// Constant part of θ_i (rad).
    pub theta_offset: f64,
    /// Whether θ_i also contains a joint variable.
    pub joint: Joint,
}

impl DhRow {
    /// A revolute joint: θ_i = `theta_offset` + q.
    pub fn revolute(alpha: f64, a: f64, d: f64, theta_offset: f64) -> Self {
        Self {
            alpha,
            a,
            d,
            theta_offset,
            joint: Joint::Revolute,
        }
    }

    /// A frame rigidly fixed to the previous one, θ_i = `theta`.
    pub fn fixed(alpha: f64, a: f64, d: f64, theta: f64) -> Self {
        Self {
            alpha,
            a,
            d,
            theta_offset: theta,
            joint: Joint::Fixed,
        }
    }

    /// The homogeneous link transform `T_{i−1,i}` for a full joint angle `theta` (θ_i,
    /// offset included), as in the lifting paper's eq. (1). Row-major.
    pub fn transform<D: Scalar>(&self, theta: D) -> [[D; 4]; 4] {
        let (st, ct) = theta.sin_cos();
        let (sa, ca) = self.alpha.sin_cos();
        let (z, o) = (c::<D>(0.0), c::<D>(1.0));
        [
            [ct, -st, z, c(self.a)],
            [st * ca, ct * ca, c(-sa), c(-sa * self.d)],
            [st * sa, ct * sa, c(ca), c(ca * self.d)],
            [z, z, z, o],
        ]
    }
}

/// How a body's mass enters the inverse dynamics.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum LoadModel {
    /// Full rigid-body inertia: the joints supply `m (a − g⃗)`, g⃗ = (0, −g), and `I φ̈`.
    #[default]
    Dynamic,
    /// Weight only: the joints supply `−m g⃗` and nothing else (the lifting paper's
    /// eq. 12, `τ_box = Jᵀ m g`). Such a body has no kinetic energy but keeps its potential
    /// energy, so energy balance still holds for the model as defined.
    QuasiStatic,
}

/// A rigid body fixed to one frame of the chain.
#[derive(Clone, Debug, PartialEq)]
pub struct Body {
    /// For reports and error messages.
    pub name: String,
    /// Index of the frame the body rides on, 1..=rows.len().
    pub frame: usize,
    /// kg.
    pub mass: f64,
    /// Position of the centre of mass on the frame's x axis, from the frame origin (m).
    pub com: f64,
    /// Moment of inertia about the body's own centre of mass, about z (kg m²).
    pub inertia: f64,
    /// Dynamic or weight-only.
    pub load: LoadModel,
}

impl Body {
    /// A dynamic rigid body (a segment, or something rigidly fixed to one such as a head).
    pub fn new(name: impl Into<String>, frame: usize, mass: f64, com: f64, inertia: f64) -> Self {
        Self {
            name: name.into(),
            frame,
            mass,
            com,
            inertia,
            load: LoadModel::Dynamic,
        }
    }

    /// A dynamic point mass at `offset` along the frame's x axis (a body with no rotational
    /// inertia, e.g. a carried load modelled by its mass at the hand).
    pub fn point_mass(name: impl Into<String>, frame: usize, offset: f64, mass: f64) -> Self {
        Self::new(name, frame, mass, offset, 0.0)
    }

    /// The same body with weight-only loading ([`LoadModel::QuasiStatic`]).
    pub fn quasi_static(mut self) -> Self {
        self.load = LoadModel::QuasiStatic;
        self
    }
}

/// Why a chain description was rejected.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ChainError {
    /// A planar chain can only twist by 0 or π.
    #[error(
        "DH row {row}: twist alpha = {alpha} rad is neither 0 nor pi; the chain would leave the plane"
    )]
    NonPlanarTwist { row: usize, alpha: f64 },
    /// Frame 0 is the base; bodies fixed to it are not part of the chain.
    #[error("body `{name}`: frame {frame} is not in 1..={frames}")]
    BadFrame {
        name: String,
        frame: usize,
        frames: usize,
    },
    /// Negative or non-finite mass, inertia or geometry.
    #[error("{what}: {value} is not a valid value")]
    BadValue { what: String, value: f64 },
}

/// Pose of one frame in the base frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame<D> {
    /// Origin (x, y) in the base frame (m).
    pub origin: [D; 2],
    /// Angle of the frame's x axis from the base x axis, counter-clockwise (rad).
    pub phi: D,
    /// The frame's z axis is `z_sign · z₀`; its y axis is `z_sign` times the x axis turned
    /// by +90°.
    pub z_sign: f64,
    /// The x axis, `(cos φ, sin φ)`: with the pose, once, as every point, body and child
    /// frame needs it and the sine and cosine of hyper-dual numbers are dear. (Private, so
    /// that no frame is built with an axis that is not its φ's.)
    axis: [D; 2],
}

impl<D: Scalar> Frame<D> {
    fn new(origin: [D; 2], phi: D, z_sign: f64) -> Self {
        Frame {
            origin,
            phi,
            z_sign,
            axis: unit(phi),
        }
    }
}

/// So that the point queries take the poses of [`frames`](PlanarChain::frames) and those of a
/// [`motion`](PlanarChain::motion) alike.
impl<D> AsRef<Frame<D>> for Frame<D> {
    fn as_ref(&self) -> &Frame<D> {
        self
    }
}

/// Pose, velocity and acceleration of one frame, all in the base frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameMotion<D> {
    pub frame: Frame<D>,
    /// Absolute angular velocity about z₀ (rad/s), i.e. φ̇.
    pub omega: D,
    /// Absolute angular acceleration about z₀ (rad/s²), i.e. φ̈.
    pub omega_dot: D,
    /// Velocity of the origin (m/s).
    pub vel: [D; 2],
    /// Acceleration of the origin, gravity not included (m/s²).
    pub acc: [D; 2],
}

impl<D> AsRef<Frame<D>> for FrameMotion<D> {
    fn as_ref(&self) -> &Frame<D> {
        &self.frame
    }
}

/// The force and moment the base exerts on the chain (through the first joint).
///
/// For a chain standing on the ground this is the ground reaction; with the base origin on
/// the floor the centre of pressure is at `x = moment / force[1]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BaseWrench<D> {
    /// Force (N), base frame.
    pub force: [D; 2],
    /// Moment about z₀ at the base origin (N m).
    pub moment: D,
}

/// A planar serial chain: a validated DH table, the bodies on its frames, and gravity.
#[derive(Clone, Debug)]
pub struct PlanarChain {
    rows: Vec<DhRow>,
    bodies: Vec<Body>,
    gravity: f64,
    /// `z_sign` of frame i (index 0 = base).
    z_signs: Vec<f64>,
    /// For each row, the index of its joint variable in q.
    joint_of_row: Vec<Option<usize>>,
    /// Body indices grouped by frame (index 0 = base, always empty).
    by_frame: Vec<Vec<usize>>,
    dof: usize,
}

#[inline]
fn perp<D: Scalar>(v: [D; 2]) -> [D; 2] {
    [-v[1], v[0]]
}

#[inline]
fn cross<D: Scalar>(r: [D; 2], f: [D; 2]) -> D {
    r[0] * f[1] - r[1] * f[0]
}

#[inline]
fn add<D: Scalar>(a: [D; 2], b: [D; 2]) -> [D; 2] {
    [a[0] + b[0], a[1] + b[1]]
}

#[inline]
fn sub<D: Scalar>(a: [D; 2], b: [D; 2]) -> [D; 2] {
    [a[0] - b[0], a[1] - b[1]]
}

#[inline]
fn scale<D: Scalar>(a: [D; 2], s: D) -> [D; 2] {
    [a[0] * s, a[1] * s]
}

#[inline]
fn unit<D: Scalar>(phi: D) -> [D; 2] {
    let (s, co) = phi.sin_cos();
    [co, s]
}

fn matmul4<D: Scalar>(a: &[[D; 4]; 4], b: &[[D; 4]; 4]) -> [[D; 4]; 4] {
    let mut m = [[c::<D>(0.0); 4]; 4];
    for (i, row) in m.iter_mut().enumerate() {
        for (j, mij) in row.iter_mut().enumerate() {
            let mut s = a[i][0] * b[0][j];
            for k in 1..4 {
                s += a[i][k] * b[k][j];
            }
            *mij = s;
        }
    }
    m
}

impl PlanarChain {
    /// Validates the table (planar twists, finite numbers) and the bodies (frame in range,
    /// non-negative mass and inertia). `gravity` is the magnitude of g, acting along −y.
    pub fn new(rows: Vec<DhRow>, bodies: Vec<Body>, gravity: f64) -> Result<Self, ChainError> {
        let bad = |what: String, value: f64| ChainError::BadValue { what, value };
        if !gravity.is_finite() {
            return Err(bad("gravity".into(), gravity));
        }
        let mut z_signs = Vec::with_capacity(rows.len() + 1);
        z_signs.push(1.0);
        let mut joint_of_row = Vec::with_capacity(rows.len());
        let mut dof = 0;
        for (r, row) in rows.iter().enumerate() {
            for (name, v) in [
                ("a", row.a),
                ("d", row.d),
                ("theta_offset", row.theta_offset),
            ] {
                if !v.is_finite() {
                    return Err(bad(format!("DH row {}: {name}", r + 1), v));
                }
            }
            let ca = row.alpha.cos();
            if !row.alpha.is_finite() || (ca.abs() - 1.0).abs() > 1e-12 {
                return Err(ChainError::NonPlanarTwist {
                    row: r + 1,
                    alpha: row.alpha,
                });
            }
            z_signs.push(z_signs[r] * ca.signum());
            joint_of_row.push(match row.joint {
                Joint::Revolute => {
                    dof += 1;
                    Some(dof - 1)
                }
                Joint::Fixed => None,
            });
        }
        let mut by_frame = vec![Vec::new(); rows.len() + 1];
        for (b, body) in bodies.iter().enumerate() {
            if body.frame == 0 || body.frame > rows.len() {
                return Err(ChainError::BadFrame {
                    name: body.name.clone(),
                    frame: body.frame,
                    frames: rows.len(),
                });
            }
            for (what, v, nonneg) in [
                ("mass", body.mass, true),
                ("inertia", body.inertia, true),
                ("com", body.com, false),
            ] {
                if !v.is_finite() || (nonneg && v < 0.0) {
                    return Err(bad(format!("body `{}`: {what}", body.name), v));
                }
            }
            by_frame[body.frame].push(b);
        }
        Ok(Self {
            rows,
            bodies,
            gravity,
            z_signs,
            joint_of_row,
            by_frame,
            dof,
        })
    }

    /// Number of joint variables (revolute rows).
    pub fn dof(&self) -> usize {
        self.dof
    }

    /// Number of frames after the base (= DH rows); frames are indexed 0..=n_frames.
    pub fn n_frames(&self) -> usize {
        self.rows.len()
    }

    pub fn rows(&self) -> &[DhRow] {
        &self.rows
    }

    pub fn bodies(&self) -> &[Body] {
        &self.bodies
    }

    /// Magnitude of g (m/s²), acting along −y.
    pub fn gravity(&self) -> f64 {
        self.gravity
    }

    /// Index of the first body with this name.
    pub fn body_index(&self, name: &str) -> Option<usize> {
        self.bodies.iter().position(|b| b.name == name)
    }

    /// The frame that revolute joint `j` turns (the joint axis is that frame's z axis).
    pub fn joint_frame(&self, j: usize) -> usize {
        self.joint_of_row
            .iter()
            .position(|&x| x == Some(j))
            .map(|r| r + 1)
            .unwrap_or_else(|| panic!("joint {j} out of range (dof = {})", self.dof))
    }

    /// `z_sign` of frame `i`: a positive torque at a joint turning frame i is
    /// counter-clockwise in the base frame when this is +1.
    pub fn z_sign(&self, frame: usize) -> f64 {
        self.z_signs[frame]
    }

    fn check(&self, what: &str, v: &[impl Sized]) {
        assert_eq!(
            v.len(),
            self.dof,
            "{what} has length {}, chain has {} joints",
            v.len(),
            self.dof
        );
    }

    /// Full θ_i of each row.
    #[inline]
    fn theta<D: Scalar>(&self, r: usize, q: &[D]) -> D {
        let off = c::<D>(self.rows[r].theta_offset);
        match self.joint_of_row[r] {
            Some(j) => q[j] + off,
            None => off,
        }
    }

    /// Pose of frames 0..=n_frames (frame 0 is the base at the origin).
    pub fn frames<D: Scalar>(&self, q: &[D]) -> Vec<Frame<D>> {
        self.check("q", q);
        let z = c::<D>(0.0);
        let mut out = Vec::with_capacity(self.rows.len() + 1);
        let mut prev = Frame::new([z, z], z, 1.0);
        out.push(prev);
        for r in 0..self.rows.len() {
            let s = self.z_signs[r + 1];
            // RotX leaves the x axis alone, so TransX moves along the previous x axis.
            let origin = add(prev.origin, scale(prev.axis, c(self.rows[r].a)));
            prev = Frame::new(origin, prev.phi + self.theta(r, q) * s, s);
            out.push(prev);
        }
        out
    }

    /// The 4×4 homogeneous transforms `T_{0,i}` for i = 0..=n_frames, by the plain DH
    /// product. [`frames`](Self::frames) is the cheap planar form of the same thing.
    pub fn dh_transforms<D: Scalar>(&self, q: &[D]) -> Vec<[[D; 4]; 4]> {
        self.check("q", q);
        let (z, o) = (c::<D>(0.0), c::<D>(1.0));
        let mut t = [[z; 4]; 4];
        for (i, row) in t.iter_mut().enumerate() {
            row[i] = o;
        }
        let mut out = Vec::with_capacity(self.rows.len() + 1);
        out.push(t);
        for (r, row) in self.rows.iter().enumerate() {
            t = matmul4(&t, &row.transform(self.theta(r, q)));
            out.push(t);
        }
        out
    }

    /// Forward pass: pose, velocity and acceleration of every frame. `None` means zero.
    fn motion_impl<D: Scalar>(
        &self,
        q: &[D],
        qd: Option<&[D]>,
        qdd: Option<&[D]>,
    ) -> Vec<FrameMotion<D>> {
        self.check("q", q);
        if let Some(v) = qd {
            self.check("qd", v);
        }
        if let Some(v) = qdd {
            self.check("qdd", v);
        }
        let z = c::<D>(0.0);
        let mut out = Vec::with_capacity(self.rows.len() + 1);
        let mut prev = FrameMotion {
            frame: Frame::new([z, z], z, 1.0),
            omega: z,
            omega_dot: z,
            vel: [z, z],
            acc: [z, z],
        };
        out.push(prev);
        for r in 0..self.rows.len() {
            let s = self.z_signs[r + 1];
            let arm = scale(prev.frame.axis, c(self.rows[r].a));
            let (mut omega, mut omega_dot) = (prev.omega, prev.omega_dot);
            if let Some(j) = self.joint_of_row[r] {
                if let Some(v) = qd {
                    omega += v[j] * s;
                }
                if let Some(a) = qdd {
                    omega_dot += a[j] * s;
                }
            }
            let vel = add(prev.vel, scale(perp(arm), prev.omega));
            let acc = sub(
                add(prev.acc, scale(perp(arm), prev.omega_dot)),
                scale(arm, prev.omega * prev.omega),
            );
            prev = FrameMotion {
                frame: Frame::new(
                    add(prev.frame.origin, arm),
                    prev.frame.phi + self.theta(r, q) * s,
                    s,
                ),
                omega,
                omega_dot,
                vel,
                acc,
            };
            out.push(prev);
        }
        out
    }

    /// Pose, velocity and acceleration (gravity not included) of frames 0..=n_frames.
    pub fn motion<D: Scalar>(&self, q: &[D], qd: &[D], qdd: &[D]) -> Vec<FrameMotion<D>> {
        self.motion_impl(q, Some(qd), Some(qdd))
    }

    /// The point at `offset` along the x axis of `frame`.
    pub fn point<D: Scalar>(&self, q: &[D], frame: usize, offset: f64) -> [D; 2] {
        Self::point_of(&self.frames(q), frame, offset)
    }

    /// [`point`](Self::point) from the poses of the frames (those of
    /// [`frames`](Self::frames) or of a [`motion`](Self::motion), the same values): one
    /// evaluation of the chain then serves the dynamics and every point.
    pub fn point_of<D: Scalar>(
        frames: &[impl AsRef<Frame<D>>],
        frame: usize,
        offset: f64,
    ) -> [D; 2] {
        let f = frames[frame].as_ref();
        add(f.origin, scale(f.axis, c(offset)))
    }

    /// The points `(frame, offset)`, from one evaluation of the frames (each with its axis):
    /// for many points on a few segments (collision samples) this is the cost of a few points,
    /// the more so with hyper-dual numbers, whose sine and cosine are dear.
    pub fn points<D: Scalar>(&self, q: &[D], points: &[(usize, f64)]) -> Vec<[D; 2]> {
        Self::points_of(&self.frames(q), points).collect()
    }

    /// [`points`](Self::points) from the poses of the frames, as
    /// [`point_of`](Self::point_of). One at a time: a caller that uses each point once need
    /// not store them (with hyper-dual numbers, copying them is dear).
    pub fn points_of<'a, D: Scalar, F: AsRef<Frame<D>>>(
        frames: &'a [F],
        points: &'a [(usize, f64)],
    ) -> impl Iterator<Item = [D; 2]> + 'a {
        points
            .iter()
            .map(move |&(frame, offset)| Self::point_of(frames, frame, offset))
    }

    /// Velocity of the point at `offset` along the x axis of `frame`.
    pub fn point_velocity<D: Scalar>(
        &self,
        q: &[D],
        qd: &[D],
        frame: usize,
        offset: f64,
    ) -> [D; 2] {
        Self::point_velocity_of(&self.motion_impl(q, Some(qd), None), frame, offset)
    }

    /// [`point_velocity`](Self::point_velocity) from the chain's [`motion`](Self::motion)
    /// (whose velocities do not depend on the accelerations).
    pub fn point_velocity_of<D: Scalar>(
        motion: &[FrameMotion<D>],
        frame: usize,
        offset: f64,
    ) -> [D; 2] {
        let m = motion[frame];
        let r = scale(m.frame.axis, c(offset));
        add(m.vel, scale(perp(r), m.omega))
    }

    /// Acceleration `J q̈ + J̇ q̇` of the point at `offset` along the x axis of `frame`.
    pub fn point_acceleration<D: Scalar>(
        &self,
        q: &[D],
        qd: &[D],
        qdd: &[D],
        frame: usize,
        offset: f64,
    ) -> [D; 2] {
        let m = self.motion_impl(q, Some(qd), Some(qdd))[frame];
        body_acc(&m, offset)
    }

    /// The 2×dof Jacobian `∂p/∂q` of the point at `offset` along the x axis of `frame`, as
    /// `[x row, y row]`.
    pub fn point_jacobian<D: Scalar>(&self, q: &[D], frame: usize, offset: f64) -> [Vec<D>; 2] {
        let frames = self.frames(q);
        let p = Self::point_of(&frames, frame, offset);
        let z = c::<D>(0.0);
        let mut jac = [vec![z; self.dof], vec![z; self.dof]];
        for (r, joint) in self.joint_of_row.iter().enumerate() {
            // Joint of row r turns frame r + 1 and everything after it about its z axis.
            if let (Some(j), true) = (*joint, r < frame) {
                let k = r + 1;
                let col = scale(perp(sub(p, frames[k].origin)), c(self.z_signs[k]));
                jac[0][j] = col[0];
                jac[1][j] = col[1];
            }
        }
        jac
    }

    /// Centre of mass of all bodies, quasi-static ones included.
    pub fn com<D: Scalar>(&self, q: &[D]) -> [D; 2] {
        self.com_of(q, |_| true)
    }

    /// Centre of mass of the bodies for which `include` is true (e.g. the body without a
    /// carried load). Panics if they have no mass.
    pub fn com_of<D: Scalar>(&self, q: &[D], include: impl Fn(&Body) -> bool) -> [D; 2] {
        let frames = self.frames(q);
        let z = c::<D>(0.0);
        let (mut acc, mut mass) = ([z, z], 0.0);
        for b in self.bodies.iter().filter(|b| include(b)) {
            let p = Self::point_of(&frames, b.frame, b.com);
            acc = add(acc, scale(p, c(b.mass)));
            mass += b.mass;
        }
        assert!(mass > 0.0, "com_of: the selected bodies have no mass");
        scale(acc, c(1.0 / mass))
    }

    /// Total mass of all bodies (kg).
    pub fn total_mass(&self) -> f64 {
        self.bodies.iter().map(|b| b.mass).sum()
    }

    /// Kinetic energy `Σ ½ m |v_c|² + ½ I φ̇²` of the dynamic bodies (quasi-static loads have
    /// none, consistently with their treatment in [`inverse_dynamics`](Self::inverse_dynamics)).
    pub fn kinetic_energy<D: Scalar>(&self, q: &[D], qd: &[D]) -> D {
        let motion = self.motion_impl(q, Some(qd), None);
        let mut t = c::<D>(0.0);
        for b in self.bodies.iter().filter(|b| b.load == LoadModel::Dynamic) {
            let v = Self::point_velocity_of(&motion, b.frame, b.com);
            let omega = motion[b.frame].omega;
            t += (v[0] * v[0] + v[1] * v[1]) * (0.5 * b.mass) + omega * omega * (0.5 * b.inertia);
        }
        t
    }

    /// Potential energy `Σ m g y_c` of all bodies, zero at the base origin's height.
    pub fn potential_energy<D: Scalar>(&self, q: &[D]) -> D {
        let frames = self.frames(q);
        let mut v = c::<D>(0.0);
        for b in &self.bodies {
            v += Self::point_of(&frames, b.frame, b.com)[1] * (b.mass * self.gravity);
        }
        v
    }

    /// Joint torques `τ = D(q) q̈ + C(q, q̇) q̇ + G(q)` (plus the weight of quasi-static
    /// loads) by recursive Newton–Euler.
    pub fn inverse_dynamics<D: Scalar>(&self, q: &[D], qd: &[D], qdd: &[D]) -> Vec<D> {
        self.rnea(q, Some(qd), Some(qdd), self.gravity).0
    }

    /// [`inverse_dynamics`](Self::inverse_dynamics) from the chain's
    /// [`motion`](Self::motion) at q, q̇, q̈.
    pub fn inverse_dynamics_of<D: Scalar>(&self, motion: &[FrameMotion<D>]) -> Vec<D> {
        self.rnea_of(motion, self.gravity).0
    }

    /// [`inverse_dynamics`](Self::inverse_dynamics) together with the wrench the base exerts
    /// on the chain (the ground reaction for a standing model).
    pub fn inverse_dynamics_with_reaction<D: Scalar>(
        &self,
        q: &[D],
        qd: &[D],
        qdd: &[D],
    ) -> (Vec<D>, BaseWrench<D>) {
        self.rnea(q, Some(qd), Some(qdd), self.gravity)
    }

    /// Joint-space mass matrix D(q) (row-major, dof×dof), one Newton–Euler pass per column
    /// with gravity and velocities off. Quasi-static loads contribute nothing to it.
    pub fn mass_matrix<D: Scalar>(&self, q: &[D]) -> Vec<Vec<D>> {
        let z = c::<D>(0.0);
        let mut e = vec![z; self.dof];
        let mut m = vec![vec![z; self.dof]; self.dof];
        for j in 0..self.dof {
            e[j] = c(1.0);
            let col = self.rnea(q, None, Some(&e), 0.0).0;
            e[j] = z;
            for (i, v) in col.into_iter().enumerate() {
                m[i][j] = v;
            }
        }
        m
    }

    fn rnea<D: Scalar>(
        &self,
        q: &[D],
        qd: Option<&[D]>,
        qdd: Option<&[D]>,
        gravity: f64,
    ) -> (Vec<D>, BaseWrench<D>) {
        self.rnea_of(&self.motion_impl(q, qd, qdd), gravity)
    }

    fn rnea_of<D: Scalar>(
        &self,
        motion: &[FrameMotion<D>],
        gravity: f64,
    ) -> (Vec<D>, BaseWrench<D>) {
        assert_eq!(motion.len(), self.rows.len() + 1, "a motion of this chain");
        let z = c::<D>(0.0);
        let mut tau = vec![z; self.dof];
        // Wrench that the parent of frame k must apply to the subtree from frame k on:
        // force, and moment about the origin of frame k (base frame, about z₀).
        let mut force = [z, z];
        let mut moment = z;
        for k in (1..motion.len()).rev() {
            let m = &motion[k];
            if k + 1 < motion.len() {
                // Carry the child's wrench from its origin to ours.
                let arm = sub(motion[k + 1].frame.origin, m.frame.origin);
                moment += cross(arm, force);
            }
            for &b in &self.by_frame[k] {
                let body = &self.bodies[b];
                let r = scale(m.frame.axis, c(body.com));
                // Force and moment about the COM the chain must supply: d'Alembert with
                // gravity as a support load m·g·ŷ.
                let (f, n) = match body.load {
                    LoadModel::Dynamic => {
                        let a = body_acc(m, body.com);
                        (
                            [a[0] * body.mass, (a[1] + gravity) * body.mass],
                            m.omega_dot * body.inertia,
                        )
                    }
                    LoadModel::QuasiStatic => ([z, c(body.mass * gravity)], z),
                };
                moment += cross(r, f) + n;
                force = add(force, f);
            }
            if let Some(j) = self.joint_of_row[k - 1] {
                // Project on the joint axis z_sign·z₀.
                tau[j] = moment * m.frame.z_sign;
            }
        }
        if motion.len() > 1 {
            moment += cross(motion[1].frame.origin, force);
        }
        (tau, BaseWrench { force, moment })
    }
}

/// Acceleration of the point at `offset` along a frame's x axis.
#[inline]
fn body_acc<D: Scalar>(m: &FrameMotion<D>, offset: f64) -> [D; 2] {
    let r = scale(m.frame.axis, c(offset));
    sub(
        add(m.acc, scale(perp(r), m.omega_dot)),
        scale(r, m.omega * m.omega),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn pendulum(load: LoadModel) -> PlanarChain {
        let mut b = Body::new("rod", 1, 2.0, 0.3, 0.05);
        b.load = load;
        PlanarChain::new(vec![DhRow::revolute(0.0, 0.0, 0.0, 0.0)], vec![b], 9.81).unwrap()
    }

    #[test]
    fn points_match_the_dh_product() {
        let ch = PlanarChain::new(
            vec![
                DhRow::revolute(0.0, 0.0, 0.0, 0.3),
                DhRow::revolute(PI, 0.8, 0.0, 0.0),
                DhRow::revolute(0.0, 0.5, 0.0, -0.2),
            ],
            vec![Body::point_mass("m", 3, 1.0, 0.4)],
            9.81,
        )
        .unwrap();
        let q = [0.4, -1.1, 2.3];
        let pts = [(1, 0.0), (2, 0.25), (1, 0.6), (3, 0.4), (2, -0.1)];
        let t = ch.dh_transforms(&q);
        for (&(frame, off), p) in pts.iter().zip(ch.points(&q, &pts)) {
            let m = &t[frame];
            let expect = [m[0][0] * off + m[0][3], m[1][0] * off + m[1][3]];
            assert!(
                (p[0] - expect[0]).abs() < 1e-14 && (p[1] - expect[1]).abs() < 1e-14,
                "{p:?} vs {expect:?} at frame {frame}, offset {off}"
            );
            assert_eq!(ch.point(&q, frame, off), p);
        }
    }

    #[test]
    fn one_motion_serves_the_dynamics_and_the_points_bit_for_bit() {
        // With hyper-dual numbers, as the derivative passes evaluate them.
        use num_dual::HyperDualVec64;
        type H = HyperDualVec64<nalgebra::Const<2>, nalgebra::Const<2>>;
        let ch = PlanarChain::new(
            vec![
                DhRow::revolute(0.0, 0.0, 0.0, 0.3),
                DhRow::revolute(PI, 0.8, 0.0, 0.0),
                DhRow::revolute(0.0, 0.5, 0.0, -0.2),
            ],
            vec![
                Body::new("a", 1, 2.0, 0.4, 0.1),
                Body::new("b", 2, 1.5, 0.2, 0.05),
                Body::point_mass("m", 3, 1.0, 0.4),
            ],
            9.81,
        )
        .unwrap();
        let seed = |v: f64, k: usize| {
            let mut e1 = nalgebra::SVector::<f64, 2>::zeros();
            let mut e2 = nalgebra::SMatrix::<f64, 1, 2>::zeros();
            e1[k % 2] = 1.0;
            e2[(k + 1) % 2] = 1.0;
            H::new(
                v,
                num_dual::Derivative::some(e1),
                num_dual::Derivative::some(e2),
                num_dual::Derivative::none(),
            )
        };
        let q: Vec<H> = [0.4, -1.1, 2.3]
            .iter()
            .enumerate()
            .map(|(k, &v)| seed(v, k))
            .collect();
        let qd: Vec<H> = [0.7, 0.2, -0.9]
            .iter()
            .enumerate()
            .map(|(k, &v)| seed(v, k + 1))
            .collect();
        let qdd: Vec<H> = [-1.5, 0.3, 2.0].iter().map(|&v| H::from_re(v)).collect();
        let pts = [(1, 0.0), (2, 0.25), (3, 0.4), (2, -0.1)];
        let motion = ch.motion(&q, &qd, &qdd);
        assert_eq!(
            ch.inverse_dynamics_of(&motion),
            ch.inverse_dynamics(&q, &qd, &qdd)
        );
        assert_eq!(
            PlanarChain::points_of(&motion, &pts).collect::<Vec<_>>(),
            ch.points(&q, &pts)
        );
        for &(frame, offset) in &pts {
            assert_eq!(
                PlanarChain::point_velocity_of(&motion, frame, offset),
                ch.point_velocity(&q, &qd, frame, offset)
            );
        }
    }

    #[test]
    fn single_pendulum_closed_form() {
        let ch = pendulum(LoadModel::Dynamic);
        let (q, qd, qdd): (f64, f64, f64) = (0.7, -1.3, 2.1);
        let tau = ch.inverse_dynamics(&[q], &[qd], &[qdd])[0];
        let expect = (0.05 + 2.0 * 0.09) * qdd + 2.0 * 9.81 * 0.3 * q.cos();
        assert!((tau - expect).abs() < 1e-12, "{tau} vs {expect}");
        // Weight only: velocity and acceleration do not matter.
        let ch = pendulum(LoadModel::QuasiStatic);
        let tau = ch.inverse_dynamics(&[q], &[qd], &[qdd])[0];
        assert!((tau - 2.0 * 9.81 * 0.3 * q.cos()).abs() < 1e-12);
        assert_eq!(ch.kinetic_energy(&[q], &[qd]), 0.0);
    }

    #[test]
    fn pi_twist_flips_rotation_and_torque_sign() {
        let ch = PlanarChain::new(
            vec![DhRow::revolute(PI, 0.0, 0.0, 0.0)],
            vec![Body::point_mass("m", 1, 1.0, 1.0)],
            10.0,
        )
        .unwrap();
        assert_eq!(ch.z_sign(1), -1.0);
        let f = ch.frames(&[0.5f64]);
        assert!((f[1].phi + 0.5).abs() < 1e-15);
        // Horizontal along +x: gravity pulls clockwise = along +q for a flipped axis, so the
        // joint must push against +q.
        let tau = ch.inverse_dynamics(&[0.0f64], &[0.0], &[0.0])[0];
        assert!((tau + 10.0).abs() < 1e-12);
    }

    #[test]
    fn rejects_bad_descriptions() {
        let e = PlanarChain::new(vec![DhRow::revolute(PI / 2.0, 0.0, 0.0, 0.0)], vec![], 9.81);
        assert!(matches!(e, Err(ChainError::NonPlanarTwist { row: 1, .. })));
        let e = PlanarChain::new(
            vec![DhRow::revolute(0.0, 0.0, 0.0, 0.0)],
            vec![Body::new("x", 2, 1.0, 0.0, 0.0)],
            9.81,
        );
        assert!(matches!(e, Err(ChainError::BadFrame { frame: 2, .. })));
        let e = PlanarChain::new(
            vec![DhRow::revolute(0.0, 0.0, 0.0, 0.0)],
            vec![Body::new("x", 1, -1.0, 0.0, 0.0)],
            9.81,
        );
        assert!(matches!(e, Err(ChainError::BadValue { .. })));
    }

    #[test]
    fn fixed_rows_take_no_joint_variable() {
        let ch = PlanarChain::new(
            vec![
                DhRow::revolute(0.0, 0.0, 0.0, 0.0),
                DhRow::fixed(0.0, 1.0, 0.0, PI / 2.0),
                DhRow::revolute(0.0, 2.0, 0.0, 0.0),
            ],
            vec![Body::point_mass("m", 3, 0.5, 1.0)],
            9.81,
        )
        .unwrap();
        assert_eq!(ch.dof(), 2);
        assert_eq!(ch.joint_frame(1), 3);
        let p = ch.point(&[0.0f64, 0.0], 3, 0.5);
        // 1 along x, then 2 along y (the fixed 90° turn), then 0.5 along y.
        assert!(
            (p[0] - 1.0).abs() < 1e-12 && (p[1] - 2.5).abs() < 1e-12,
            "{p:?}"
        );
    }

    #[test]
    fn base_wrench_of_a_static_pendulum_is_its_weight() {
        let ch = pendulum(LoadModel::Dynamic);
        let (_, w) = ch.inverse_dynamics_with_reaction(&[0.4f64], &[0.0], &[0.0]);
        assert!(w.force[0].abs() < 1e-12);
        assert!((w.force[1] - 2.0 * 9.81).abs() < 1e-12);
        assert!((w.moment - 2.0 * 9.81 * 0.3 * 0.4f64.cos()).abs() < 1e-12);
    }
}
