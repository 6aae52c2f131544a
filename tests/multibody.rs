//! Checks of the planar multibody module against independent closed forms, built on the
//! lifting model of the spec (problems/lifting/SPEC.md §1–2): Table 3 segments, the
//! head on the trunk, a 9 kg box at the wrist.

use nalgebra::{Const, SVector, U1};
use num_dual::{Dual2_64, Dual2SVec64, Dual64, DualSVec64, hessian};
use predyn::Scalar;
use predyn::multibody::*;
use std::f64::consts::PI;

const G: f64 = 9.81;
const LEN: [f64; 5] = [0.50, 0.46, 0.66, 0.32, 0.30];
const MASS: [f64; 5] = [9.68, 33.48, 41.65, 6.36, 4.80];
const COM: [f64; 5] = [0.147, 0.209, 0.360, 0.144, 0.130];
const INERTIA: [f64; 5] = [0.183, 0.505, 0.325, 0.070, 0.035];
const HEAD: (f64, f64, f64) = (6.0, 0.66 + 0.058, 0.009); // mass, COM from the hip, inertia
const BOX: f64 = 9.0;
/// Sense of each joint axis in the base frame (the two π twists flip the hip only).
const SIGN: [f64; 5] = [1.0, 1.0, -1.0, 1.0, 1.0];

/// The spec's chain; `box_load = None` leaves the box out.
fn lifting_chain(box_load: Option<LoadModel>) -> PlanarChain {
    let rows = vec![
        DhRow::revolute(0.0, 0.0, 0.0, 0.0),
        DhRow::revolute(0.0, LEN[0], 0.0, 0.0),
        DhRow::revolute(PI, LEN[1], 0.0, 0.0),
        DhRow::revolute(PI, LEN[2], 0.0, 0.0),
        DhRow::revolute(0.0, LEN[3], 0.0, 0.0),
        DhRow::fixed(0.0, LEN[4], 0.0, 0.0),
    ];
    let names = ["shank", "thigh", "trunk", "upper arm", "forearm"];
    let mut bodies: Vec<Body> = (0..5)
        .map(|i| Body::new(names[i], i + 1, MASS[i], COM[i], INERTIA[i]))
        .collect();
    bodies.push(Body::new("head", 3, HEAD.0, HEAD.1, HEAD.2));
    if let Some(load) = box_load {
        let mut b = Body::point_mass("box", 6, 0.0, BOX);
        b.load = load;
        bodies.push(b);
    }
    PlanarChain::new(rows, bodies, G).unwrap()
}

// ---------- independent closed forms (spec §1, paper eqs. 3–11) ----------

fn e<D: Scalar>(phi: D) -> [D; 2] {
    [phi.cos(), phi.sin()]
}

fn phis<D: Scalar>(q: &[D]) -> [D; 5] {
    let p1 = q[0];
    let p2 = p1 + q[1];
    let p3 = p2 - q[2];
    let p4 = p3 + q[3];
    let p5 = p4 + q[4];
    [p1, p2, p3, p4, p5]
}

fn phi_dots<D: Scalar>(qd: &[D]) -> [D; 5] {
    phis(qd) // the same linear map
}

/// Ankle, knee, hip, shoulder, elbow, wrist.
fn joints<D: Scalar>(q: &[D]) -> [[D; 2]; 6] {
    let phi = phis(q);
    let z = D::from(0.0);
    let mut p = [[z, z]; 6];
    for i in 0..5 {
        let u = e(phi[i]);
        p[i + 1] = [p[i][0] + u[0] * LEN[i], p[i][1] + u[1] * LEN[i]];
    }
    p
}

/// (position, absolute angle index, mass, inertia, has kinetic energy) of every body.
struct Point<D> {
    pos: [D; 2],
    vel: [D; 2],
    phi_dot: D,
    mass: f64,
    inertia: f64,
    dynamic: bool,
}

/// Velocity of `base + r e(φ_k)` given the velocity of `base`.
fn carry<D: Scalar>(v: [D; 2], r: f64, phi: D, phid: D) -> [D; 2] {
    [v[0] - phi.sin() * phid * r, v[1] + phi.cos() * phid * r]
}

fn closed_form_bodies<D: Scalar>(q: &[D], qd: &[D], box_load: Option<LoadModel>) -> Vec<Point<D>> {
    let phi = phis(q);
    let phid = phi_dots(qd);
    let jp = joints(q);
    let z = D::from(0.0);
    // Joint velocities by the same recursion as the positions.
    let mut jv = [[z, z]; 6];
    for i in 0..5 {
        jv[i + 1] = carry(jv[i], LEN[i], phi[i], phid[i]);
    }
    let at = |k: usize, r: f64| {
        let u = e(phi[k]);
        [jp[k][0] + u[0] * r, jp[k][1] + u[1] * r]
    };
    let mut out: Vec<Point<D>> = (0..5)
        .map(|i| Point {
            pos: at(i, COM[i]),
            vel: carry(jv[i], COM[i], phi[i], phid[i]),
            phi_dot: phid[i],
            mass: MASS[i],
            inertia: INERTIA[i],
            dynamic: true,
        })
        .collect();
    out.push(Point {
        pos: at(2, HEAD.1),
        vel: carry(jv[2], HEAD.1, phi[2], phid[2]),
        phi_dot: phid[2],
        mass: HEAD.0,
        inertia: HEAD.2,
        dynamic: true,
    });
    if let Some(load) = box_load {
        out.push(Point {
            pos: jp[5],
            vel: jv[5],
            phi_dot: phid[4],
            mass: BOX,
            inertia: 0.0,
            dynamic: load == LoadModel::Dynamic,
        });
    }
    out
}

/// L = T − V from the closed forms; quasi-static loads have weight but no kinetic energy.
fn lagrangian<D: Scalar>(q: &[D], qd: &[D], box_load: Option<LoadModel>) -> D {
    let mut l = D::from(0.0);
    for b in closed_form_bodies(q, qd, box_load) {
        if b.dynamic {
            let v2 = b.vel[0] * b.vel[0] + b.vel[1] * b.vel[1];
            l += v2 * (0.5 * b.mass) + b.phi_dot * b.phi_dot * (0.5 * b.inertia);
        }
        l -= b.pos[1] * (b.mass * G);
    }
    l
}

/// Euler–Lagrange torques and the mass matrix ∂²L/∂q̇², by a Hessian over (q, q̇).
fn euler_lagrange(
    q: &[f64; 5],
    qd: &[f64; 5],
    qdd: &[f64; 5],
    box_load: Option<LoadModel>,
) -> ([f64; 5], [[f64; 5]; 5]) {
    let x = SVector::<f64, 10>::from_iterator(q.iter().chain(qd).copied());
    let (_, grad, h) = hessian(
        |x: SVector<Dual2SVec64<10>, 10>| {
            lagrangian(&x.as_slice()[..5], &x.as_slice()[5..], box_load)
        },
        &x,
    );
    let mut tau = [0.0; 5];
    let mut m = [[0.0; 5]; 5];
    for i in 0..5 {
        let mut t = -grad[i];
        for j in 0..5 {
            t += h[(5 + i, 5 + j)] * qdd[j] + h[(5 + i, j)] * qd[j];
            m[i][j] = h[(5 + i, 5 + j)];
        }
        tau[i] = t;
    }
    (tau, m)
}

// ---------- helpers ----------

/// xorshift64*: deterministic, no dependency.
struct Rng(u64);
impl Rng {
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let u = (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64;
        lo + (hi - lo) * u
    }
    fn state(&mut self) -> ([f64; 5], [f64; 5], [f64; 5]) {
        let lo = [55.0, 0.0, -20.0, -240.0, 0.0];
        let hi = [110.0, 150.0, 130.0, -10.0, 150.0];
        let q = std::array::from_fn(|i| self.uniform(lo[i], hi[i]).to_radians());
        let qd = std::array::from_fn(|_| self.uniform(-3.0, 3.0));
        let qdd = std::array::from_fn(|_| self.uniform(-20.0, 20.0));
        (q, qd, qdd)
    }
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m, x| m.max(x.abs()))
}

fn deg(q: [f64; 5]) -> [f64; 5] {
    q.map(f64::to_radians)
}

/// Gravity torques by hand: τ_j = s_j Σ_{bodies beyond joint j} m g (x_com − x_joint).
fn hand_gravity_torques(q: &[f64; 5], box_load: Option<LoadModel>) -> [f64; 5] {
    let jp = joints(q);
    let bodies = closed_form_bodies(q, &[0.0; 5], box_load);
    // Frame each body rides on: segments 1..5, head on the trunk, box on the wrist.
    let frame = [1, 2, 3, 4, 5, 3, 6];
    std::array::from_fn(|j| {
        let beyond = bodies.iter().zip(frame).filter(|(_, f)| *f > j);
        SIGN[j]
            * beyond
                .map(|(b, _)| b.mass * G * (b.pos[0] - jp[j][0]))
                .sum::<f64>()
    })
}

// ---------- 1. DH product ----------

#[test]
fn dh_product_matches_closed_form_kinematics() {
    let chain = lifting_chain(Some(LoadModel::Dynamic));
    let mut rng = Rng(0x1234_5678_9abc_def1);
    for _ in 0..50 {
        let q: [f64; 5] = std::array::from_fn(|_| rng.uniform(-2.0 * PI, 2.0 * PI));
        let t = chain.dh_transforms(&q);
        let frames = chain.frames(&q);
        let jp = joints(&q);
        let phi = phis(&q);
        // Frame i (1..=6) sits at [ankle, knee, hip, shoulder, elbow, wrist][i − 1], its x
        // axis along segment i (the wrist frame continues the forearm).
        let z_sign = [1.0, 1.0, -1.0, 1.0, 1.0, 1.0];
        for i in 1..=6 {
            let (p, ph) = (jp[i - 1], phi[(i - 1).min(4)]);
            let m = &t[i];
            let expect_rot = [
                [ph.cos(), -z_sign[i - 1] * ph.sin(), 0.0],
                [ph.sin(), z_sign[i - 1] * ph.cos(), 0.0],
                [0.0, 0.0, z_sign[i - 1]],
            ];
            for r in 0..3 {
                for c in 0..3 {
                    assert!(
                        (m[r][c] - expect_rot[r][c]).abs() < 1e-12,
                        "T{i} rot {r}{c}"
                    );
                }
            }
            assert!((m[0][3] - p[0]).abs() < 1e-12, "T{i} x");
            assert!((m[1][3] - p[1]).abs() < 1e-12, "T{i} y");
            assert!(m[2][3].abs() < 1e-12, "T{i} z");
            assert_eq!(m[3], [0.0, 0.0, 0.0, 1.0]);
            // The planar composition agrees.
            let f = frames[i];
            assert!((f.origin[0] - p[0]).abs() < 1e-12 && (f.origin[1] - p[1]).abs() < 1e-12);
            assert!((f.phi - ph).abs() < 1e-12);
            assert_eq!(f.z_sign, z_sign[i - 1]);
        }
        // Points and the COM.
        let w = chain.point(&q, 5, LEN[4]);
        assert!((w[0] - jp[5][0]).abs() < 1e-12 && (w[1] - jp[5][1]).abs() < 1e-12);
        let bodies = closed_form_bodies(&q, &[0.0; 5], Some(LoadModel::Dynamic));
        let mt: f64 = bodies.iter().map(|b| b.mass).sum();
        let com = chain.com(&q);
        for (k, ck) in com.iter().enumerate() {
            let c = bodies.iter().map(|b| b.mass * b.pos[k]).sum::<f64>() / mt;
            assert!((ck - c).abs() < 1e-12);
        }
        let body_only = chain.com_of(&q, |b| b.name != "box");
        let c0 = bodies[..6].iter().map(|b| b.mass * b.pos[0]).sum::<f64>()
            / bodies[..6].iter().map(|b| b.mass).sum::<f64>();
        assert!((body_only[0] - c0).abs() < 1e-12);
    }
    assert!((chain.total_mass() - 110.97).abs() < 1e-12);
}

#[test]
fn upright_pose_is_upright() {
    let chain = lifting_chain(None);
    let q = deg([90.0, 0.0, 0.0, -180.0, 0.0]);
    let f = chain.frames(&q);
    let shoulder = f[4].origin;
    let wrist = f[6].origin;
    assert!(shoulder[0].abs() < 1e-12 && (shoulder[1] - 1.62).abs() < 1e-12);
    // Arms hang: the wrist is below the shoulder by the arm length.
    assert!(wrist[0].abs() < 1e-12 && (wrist[1] - (1.62 - 0.62)).abs() < 1e-12);
}

// ---------- 2. Euler–Lagrange ----------

#[test]
fn inverse_dynamics_matches_euler_lagrange() {
    let mut rng = Rng(42);
    for load in [Some(LoadModel::Dynamic), Some(LoadModel::QuasiStatic), None] {
        let chain = lifting_chain(load);
        for _ in 0..20 {
            let (q, qd, qdd) = rng.state();
            let tau = chain.inverse_dynamics(&q, &qd, &qdd);
            let (el, m_el) = euler_lagrange(&q, &qd, &qdd, load);
            let scale = max_abs(&el).max(1.0);
            for j in 0..5 {
                assert!(
                    (tau[j] - el[j]).abs() < 1e-9 * scale,
                    "{load:?} joint {j}: RNEA {} vs EL {} (q = {q:?})",
                    tau[j],
                    el[j]
                );
            }
            // Mass matrix and kinetic energy ½ q̇ᵀ D q̇.
            let m = chain.mass_matrix(&q);
            let ms = m.iter().flatten().fold(0.0f64, |a, x| a.max(x.abs()));
            let mut ke = 0.0;
            for i in 0..5 {
                for j in 0..5 {
                    assert!((m[i][j] - m_el[i][j]).abs() < 1e-10 * ms, "D[{i}][{j}]");
                    ke += 0.5 * qd[i] * m[i][j] * qd[j];
                }
            }
            let t = chain.kinetic_energy(&q, &qd);
            assert!((t - ke).abs() < 1e-10 * t.abs().max(1.0));
            let v = chain.potential_energy(&q);
            let l = lagrangian(&q, &qd, load);
            assert!((t - v - l).abs() < 1e-10 * l.abs().max(1.0));
        }
    }
}

// ---------- 3. energy balance ----------

/// q(t) = a + Σ_k b_k sin(w_k t + c_k) per joint, with its first two derivatives.
struct Trajectory {
    a: [f64; 5],
    b: [[f64; 3]; 5],
    w: [f64; 3],
    c: [[f64; 3]; 5],
}

impl Trajectory {
    fn random(rng: &mut Rng) -> Self {
        Self {
            a: std::array::from_fn(|_| rng.uniform(-1.5, 1.5)),
            b: std::array::from_fn(|_| std::array::from_fn(|_| rng.uniform(-0.8, 0.8))),
            w: [1.3, 2.9, 5.1],
            c: std::array::from_fn(|_| std::array::from_fn(|_| rng.uniform(0.0, 2.0 * PI))),
        }
    }

    fn eval<D: Scalar>(&self, t: D) -> ([D; 5], [D; 5], [D; 5]) {
        let mut q = [D::from(0.0); 5];
        let mut qd = q;
        let mut qdd = q;
        for j in 0..5 {
            q[j] = D::from(self.a[j]);
            for k in 0..3 {
                let (s, c) = (t * self.w[k] + self.c[j][k]).sin_cos();
                q[j] += s * self.b[j][k];
                qd[j] += c * (self.b[j][k] * self.w[k]);
                qdd[j] -= s * (self.b[j][k] * self.w[k] * self.w[k]);
            }
        }
        (q, qd, qdd)
    }
}

#[test]
fn joint_power_equals_rate_of_energy() {
    let mut rng = Rng(7);
    for load in [Some(LoadModel::Dynamic), Some(LoadModel::QuasiStatic), None] {
        let chain = lifting_chain(load);
        for _ in 0..5 {
            let traj = Trajectory::random(&mut rng);
            for i in 0..10 {
                let t = 0.13 * i as f64;
                let (q, qd, qdd) = traj.eval(Dual64::from(t).derivative());
                let energy = chain.kinetic_energy(&q, &qd) + chain.potential_energy(&q);
                let (q, qd, qdd) = (q.map(|x| x.re), qd.map(|x| x.re), qdd.map(|x| x.re));
                let tau = chain.inverse_dynamics(&q, &qd, &qdd);
                let power: f64 = tau.iter().zip(&qd).map(|(a, b)| a * b).sum();
                let scale: f64 = tau.iter().zip(&qd).map(|(a, b)| (a * b).abs()).sum();
                assert!(
                    (power - energy.eps).abs() < 1e-8 * scale.max(1.0),
                    "{load:?} t = {t}: power {power} vs dE/dt {}",
                    energy.eps
                );
            }
        }
    }
}

#[test]
fn point_velocity_and_acceleration_are_time_derivatives() {
    let chain = lifting_chain(Some(LoadModel::Dynamic));
    let mut rng = Rng(99);
    let traj = Trajectory::random(&mut rng);
    for i in 0..10 {
        let (q, qd, qdd) = traj.eval(Dual64::from(0.11 * i as f64).derivative());
        for (frame, offset) in [(6, 0.0), (3, HEAD.1), (2, 0.1), (5, 0.13)] {
            let p = chain.point(&q, frame, offset);
            let v = chain.point_velocity(&q, &qd, frame, offset);
            let a = chain.point_acceleration(&q, &qd, &qdd, frame, offset);
            for k in 0..2 {
                assert!((v[k].re - p[k].eps).abs() < 1e-12, "velocity");
                assert!((a[k].re - v[k].eps).abs() < 1e-10, "acceleration");
            }
            // J q̇ is the velocity.
            let qr = q.map(|x| x.re);
            let jac = chain.point_jacobian(&qr, frame, offset);
            for k in 0..2 {
                let jv: f64 = (0..5).map(|j| jac[k][j] * qd[j].re).sum();
                assert!((jv - v[k].re).abs() < 1e-12, "J q̇");
            }
        }
    }
}

// ---------- 4. static postures ----------

#[test]
fn static_torques_match_hand_moments() {
    let zero = [0.0; 5];
    for load in [Some(LoadModel::Dynamic), Some(LoadModel::QuasiStatic), None] {
        let chain = lifting_chain(load);
        for q in [
            deg([90.0, 0.0, 0.0, -180.0, 0.0]),
            deg([75.0, 70.0, 80.0, -140.0, 60.0]),
            deg([100.0, 20.0, 110.0, -60.0, 30.0]),
        ] {
            let tau = chain.inverse_dynamics(&q, &zero, &zero);
            let hand = hand_gravity_torques(&q, load);
            for j in 0..5 {
                assert!((tau[j] - hand[j]).abs() < 1e-10, "{load:?} {q:?} joint {j}");
            }
        }
    }
    // Upright, arms hanging: every COM is over its joints, no torque anywhere.
    let chain = lifting_chain(Some(LoadModel::Dynamic));
    let tau = chain.inverse_dynamics(&deg([90.0, 0.0, 0.0, -180.0, 0.0]), &zero, &zero);
    assert!(max_abs(&tau) < 1e-12, "{tau:?}");

    // Everything stretched out along +x (q = 0), the numbers written out: a positive torque
    // holds a segment up against gravity, except at the hip whose axis is flipped.
    let tau = chain.inverse_dynamics(&zero, &zero, &zero);
    let elbow = G * (4.80 * 0.130 + BOX * 0.30);
    let shoulder = G * (6.36 * 0.144 + 4.80 * (0.32 + 0.130) + BOX * (0.32 + 0.30));
    let hip = -G
        * (41.65 * 0.360
            + 6.0 * (0.66 + 0.058)
            + 6.36 * (0.66 + 0.144)
            + 4.80 * (0.66 + 0.32 + 0.130)
            + BOX * (0.66 + 0.32 + 0.30));
    assert!((tau[4] - elbow).abs() < 1e-10, "{} vs {elbow}", tau[4]);
    assert!(
        (tau[3] - shoulder).abs() < 1e-10,
        "{} vs {shoulder}",
        tau[3]
    );
    assert!((tau[2] - hip).abs() < 1e-10, "{} vs {hip}", tau[2]);
    assert!((hip + 404.7943464).abs() < 1e-6);
}

// ---------- 5. derivatives through dual numbers ----------

#[test]
fn dual_jacobian_matches_finite_differences() {
    let chain = lifting_chain(Some(LoadModel::Dynamic));
    let mut rng = Rng(2024);
    for _ in 0..5 {
        let (q, qd, qdd) = rng.state();
        let x: [f64; 15] = std::array::from_fn(|i| [q, qd, qdd][i / 5][i % 5]);
        let xd: [DualSVec64<15>; 15] =
            std::array::from_fn(|i| DualSVec64::<15>::from_re(x[i]).derivative(i));
        let tau = chain.inverse_dynamics(&xd[..5], &xd[5..10], &xd[10..]);
        let f = |x: &[f64; 15]| chain.inverse_dynamics(&x[..5], &x[5..10], &x[10..]);
        let scale = max_abs(&f(&x)).max(1.0);
        for (i, xi) in x.iter().enumerate() {
            let h = 1e-5 * xi.abs().max(1.0);
            let (mut xp, mut xm) = (x, x);
            xp[i] += h;
            xm[i] -= h;
            let (fp, fm) = (f(&xp), f(&xm));
            for j in 0..5 {
                let fd = (fp[j] - fm[j]) / (2.0 * h);
                let ad = tau[j].eps.unwrap_generic(Const::<15>, U1)[i];
                assert!((fd - ad).abs() < 1e-6 * scale, "dτ{j}/dx{i}: {ad} vs {fd}");
            }
        }
        // Directional first and second derivatives with Dual64 / Dual2_64.
        let dir: [f64; 15] = std::array::from_fn(|_| rng.uniform(-1.0, 1.0));
        let along = |s: f64| std::array::from_fn::<f64, 15, _>(|i| x[i] + s * dir[i]);
        let d1: [Dual64; 15] = std::array::from_fn(|i| Dual64::new(x[i], dir[i]));
        let d2: [Dual2_64; 15] = std::array::from_fn(|i| Dual2_64::new(x[i], dir[i], 0.0));
        let t1 = chain.inverse_dynamics(&d1[..5], &d1[5..10], &d1[10..]);
        let t2 = chain.inverse_dynamics(&d2[..5], &d2[5..10], &d2[10..]);
        let h = 1e-4;
        let (fp, f0, fm) = (f(&along(h)), f(&x), f(&along(-h)));
        for j in 0..5 {
            assert!((t1[j].re - f0[j]).abs() < 1e-12 * scale);
            assert!((t2[j].v1 - t1[j].eps).abs() < 1e-12 * scale);
            let fd2 = (fp[j] - 2.0 * f0[j] + fm[j]) / (h * h);
            assert!(
                (t2[j].v2 - fd2).abs() < 1e-4 * scale,
                "d²τ{j}: {} vs {fd2}",
                t2[j].v2
            );
        }
    }
}

// ---------- 6. load models ----------

#[test]
fn box_load_is_jacobian_transpose_times_support_force() {
    let bare = lifting_chain(None);
    let quasi = lifting_chain(Some(LoadModel::QuasiStatic));
    let dynamic = lifting_chain(Some(LoadModel::Dynamic));
    let mut rng = Rng(5);
    for _ in 0..20 {
        let (q, qd, qdd) = rng.state();
        let t0 = bare.inverse_dynamics(&q, &qd, &qdd);
        let ts = quasi.inverse_dynamics(&q, &qd, &qdd);
        let td = dynamic.inverse_dynamics(&q, &qd, &qdd);
        let jac = bare.point_jacobian(&q, 6, 0.0);
        let a = bare.point_acceleration(&q, &qd, &qdd, 6, 0.0);
        for j in 0..5 {
            // Paper eq. 12: τ_box = Jᵀ m g (the hand holds the weight up).
            let stat = jac[1][j] * BOX * G;
            assert!((ts[j] - t0[j] - stat).abs() < 1e-10, "static joint {j}");
            // Spec default: τ_box = Jᵀ m (a − g).
            let dynm = jac[0][j] * BOX * a[0] + jac[1][j] * BOX * (a[1] + G);
            assert!((td[j] - t0[j] - dynm).abs() < 1e-9, "dynamic joint {j}");
        }
    }
}

#[test]
fn point_jacobian_matches_dual_derivative() {
    let chain = lifting_chain(None);
    let mut rng = Rng(11);
    for _ in 0..10 {
        let (q, _, _) = rng.state();
        let qd: [DualSVec64<5>; 5] =
            std::array::from_fn(|i| DualSVec64::from_re(q[i]).derivative(i));
        for (frame, offset) in [(6, 0.0), (3, 0.3), (1, 0.147)] {
            let p = chain.point(&qd, frame, offset);
            let jac = chain.point_jacobian(&q, frame, offset);
            for k in 0..2 {
                let grad = p[k].eps.unwrap_generic(Const::<5>, U1);
                for j in 0..5 {
                    assert!(
                        (grad[j] - jac[k][j]).abs() < 1e-13,
                        "J[{k}][{j}] frame {frame}"
                    );
                }
            }
        }
    }
}

#[test]
fn base_reaction_is_the_ground_reaction() {
    // F = Σ m (a_c + g ŷ) over all bodies; the moment about the ankle is τ1, so the
    // centre of pressure is τ1 / F_y.
    for load in [LoadModel::Dynamic, LoadModel::QuasiStatic] {
        let chain = lifting_chain(Some(load));
        let mut rng = Rng(3);
        for _ in 0..10 {
            let (q, qd, qdd) = rng.state();
            let (tau, w) = chain.inverse_dynamics_with_reaction(&q, &qd, &qdd);
            let mut f = [0.0; 2];
            for b in chain.bodies() {
                let a = match b.load {
                    LoadModel::Dynamic => chain.point_acceleration(&q, &qd, &qdd, b.frame, b.com),
                    LoadModel::QuasiStatic => [0.0, 0.0],
                };
                f[0] += b.mass * a[0];
                f[1] += b.mass * (a[1] + G);
            }
            assert!((w.force[0] - f[0]).abs() < 1e-9 && (w.force[1] - f[1]).abs() < 1e-9);
            assert!((w.moment - tau[0]).abs() < 1e-12);
        }
    }
}
