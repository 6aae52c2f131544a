//! The CasADi + IPOPT peer (`peer/lifting_casadi.py`, run by `peer/compare`) must solve the
//! problem predyn solves: its constants are read from the script and compared with the
//! problem file's. (The peer itself needs Python, CasADi and minutes, so the test suite does
//! not run it; `peer/compare` does.)

use predyn::problems::lifting::{
    COLLISION_SAMPLES, COLLISION_SHARPNESS, GUESS_POSTURE_DEG, LiftingParams, SEGMENTS,
};

const SCRIPT: &str = include_str!("../peer/lifting_casadi.py");

/// The numbers of the script's line `NAME = …` (a number, a list or a dict of numbers).
fn numbers(name: &str) -> Vec<f64> {
    let line = SCRIPT
        .lines()
        .find(|l| l.starts_with(&format!("{name} = ")))
        .unwrap_or_else(|| panic!("peer/lifting_casadi.py has no line `{name} = …`"));
    let value = &line[name.len() + 3..];
    value
        .split(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-' || c == 'e'))
        .filter(|t| t.chars().any(|c| c.is_ascii_digit()))
        .map(|t| {
            t.parse()
                .unwrap_or_else(|_| panic!("`{t}` in the line of {name}"))
        })
        .collect()
}

#[test]
fn the_peer_uses_the_problem_files_numbers() {
    let p = LiftingParams::default();
    let body = &SEGMENTS[..5];
    let head = &SEGMENTS[5];
    let field = |f: fn(&predyn::problems::lifting::Segment) -> f64| -> Vec<f64> {
        body.iter().map(f).collect()
    };
    let cases: Vec<(&str, Vec<f64>)> = vec![
        ("LENGTH", field(|s| s.length)),
        ("MASS", field(|s| s.mass)),
        ("COM", field(|s| s.com)),
        ("INERTIA", field(|s| s.inertia)),
        ("HEAD", vec![head.length, head.mass, head.com, head.inertia]),
        ("G", vec![p.gravity]),
        ("BOX", vec![p.box_mass, p.box_depth, p.box_height]),
        ("WRIST_START", p.wrist_start.to_vec()),
        ("WRIST_END", p.wrist_end.to_vec()),
        ("DURATION", vec![p.duration]),
        ("W_REG", vec![p.w_reg]),
        ("Q_MIN", p.joint_min_deg.to_vec()),
        ("Q_MAX", p.joint_max_deg.to_vec()),
        ("TAU_MAX", p.torque_max.to_vec()),
        ("SHARPNESS", vec![COLLISION_SHARPNESS]),
        ("SAMPLES", vec![COLLISION_SAMPLES as f64]),
        ("GUESS_DEG", GUESS_POSTURE_DEG.to_vec()),
    ];
    for (name, expected) in cases {
        assert_eq!(numbers(name), expected, "peer constant {name}");
    }
    assert!(
        matches!(p.box_load, predyn::problems::lifting::BoxLoad::Dynamic),
        "the peer models the box as a point mass of the Lagrangian: the dynamic load"
    );
}

#[test]
fn the_number_reader_reads_what_the_script_says() {
    assert_eq!(numbers("WRIST_START"), vec![0.490, 0.365]);
    assert_eq!(numbers("SAMPLES"), vec![10.0]);
    assert_eq!(numbers("Q_MIN"), vec![55.0, 0.0, -20.0, -240.0, 0.0]);
}
