//! The `predyn` binary: its commands, its outputs and the validation of `show`. The error
//! messages of bad command lines and parameter files are in `tests/errors.rs`.

mod common;

use common::{TempDir, predyn, stderr, stdout};
use predyn::solution::Solution;
use std::path::Path;
use std::process::Output;

/// Asserts a failed run: exit code 1, nothing on stdout, exactly `message` on stderr.
fn assert_error(o: &Output, message: &str) {
    assert_eq!(
        o.status.code(),
        Some(1),
        "stdout: {}\nstderr: {}",
        stdout(o),
        stderr(o)
    );
    assert_eq!(stderr(o).trim_end(), format!("error: {message}"));
    assert_eq!(stdout(o), "");
}

/// Solves block_move quietly into `dir`.
fn solve_block_move(dir: &Path) -> Output {
    predyn(&[
        "solve",
        "block_move",
        "--quiet",
        "--out",
        dir.to_str().unwrap(),
    ])
}

#[test]
fn list_shows_every_registered_problem() {
    let o = predyn(&["list"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(out.lines().any(|l| l.starts_with("block_move ")), "{out}");
    for e in predyn::problems::REGISTRY {
        assert!(
            out.lines()
                .any(|l| l.split_whitespace().next() == Some(e.name)),
            "{} missing from:\n{out}",
            e.name
        );
    }
    assert_eq!(out.lines().count(), predyn::problems::REGISTRY.len());
}

#[test]
fn solve_writes_the_results_and_show_reads_them_back() {
    let tmp = TempDir::new("solve");
    let dir = tmp.join("out");
    let o = solve_block_move(&dir);
    assert_eq!(o.status.code(), Some(0), "{}{}", stdout(&o), stderr(&o));
    assert_eq!(stderr(&o), "", "--quiet prints no log");
    for f in [
        "solution.json",
        "trajectory.csv",
        "trajectory.svg",
        "report.html",
        "report.json",
    ] {
        assert!(dir.join(f).is_file(), "{f} missing");
    }
    // No temporary or probe files are left behind.
    let names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names.len(), 5, "{names:?}");

    let s = Solution::read(&dir).unwrap();
    assert_eq!(s.problem, "block_move");
    assert!(s.status.is_success());
    assert!((s.objective - 12.0).abs() < 1e-6, "{}", s.objective);
    assert_eq!(s.time.len(), 41, "HS with 20 intervals has 41 points");

    let csv = std::fs::read_to_string(dir.join("trajectory.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some("t,x,v,u"));
    assert_eq!(lines.count(), 41);
    let svg = std::fs::read_to_string(dir.join("trajectory.svg")).unwrap();
    assert!(svg.contains("<svg") && svg.trim_end().ends_with("</svg>"));

    let out = stdout(&o);
    assert!(out.starts_with("block_move: Converged"), "{out}");
    assert!(
        out.trim_end()
            .ends_with(&format!("results written to {}/", dir.display())),
        "{out}"
    );

    // `show` prints the same summary, from the directory or from the file.
    for arg in [dir.clone(), dir.join("solution.json")] {
        let shown = predyn(&["show", arg.to_str().unwrap()]);
        assert!(shown.status.success(), "{}", stderr(&shown));
        assert!(!shown.stdout.is_empty());
        assert!(
            out.starts_with(&stdout(&shown)),
            "show:\n{}\nsolve:\n{out}",
            stdout(&shown)
        );
        assert_eq!(stdout(&shown), s.summary());
    }
}

#[test]
fn a_solve_that_does_not_converge_exits_with_2_and_still_writes() {
    let tmp = TempDir::new("limit");
    let o = predyn(&[
        "solve",
        "block_move",
        "--quiet",
        "--max-iter",
        "0",
        "--out",
        tmp.path().to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}{}", stdout(&o), stderr(&o));
    assert!(stdout(&o).contains("IterationLimit"), "{}", stdout(&o));
    let s = Solution::read(tmp.path()).unwrap();
    assert!(!s.status.is_success());
    assert!(!s.message.is_empty());
}

/// `-n 10,40` solves on both meshes and writes the last; `--guess DIR` starts another solve
/// (here of another method) from what it wrote; a start of another problem is an error.
#[test]
fn a_mesh_list_sequences_and_guess_starts_from_a_written_solution() {
    let tmp = TempDir::new("sequence");
    let (a, b, c) = (tmp.join("a"), tmp.join("b"), tmp.join("c"));
    let (a, b, c) = (
        a.to_str().unwrap(),
        b.to_str().unwrap(),
        c.to_str().unwrap(),
    );
    let o = predyn(&[
        "solve",
        "brachistochrone",
        "-n",
        "10,40",
        "--quiet",
        "--out",
        a,
    ]);
    assert_eq!(o.status.code(), Some(0), "{}{}", stdout(&o), stderr(&o));
    let out = stdout(&o);
    assert!(out.contains("method = hs with 40 intervals"), "{out}");
    assert!(
        out.contains("solved before, in order: hs N = 10 (Converged, "),
        "{out}"
    );
    let s = Solution::read(Path::new(a)).unwrap();
    assert_eq!((s.intervals, s.stages.len()), (40, 1));
    let shown = predyn(&["show", a]);
    assert_eq!(stdout(&shown), s.summary(), "the stages are read back");
    let o = predyn(&[
        "solve",
        "brachistochrone",
        "--guess",
        a,
        "--method",
        "trap",
        "-n",
        "40",
        "--quiet",
        "--out",
        b,
    ]);
    assert_eq!(o.status.code(), Some(0), "{}{}", stdout(&o), stderr(&o));
    let t = Solution::read(Path::new(b)).unwrap();
    assert_eq!(
        (t.method.short(), t.intervals, t.stages.len()),
        ("trap", 40, 0)
    );
    assert!((t.final_time - s.final_time).abs() < 1e-3);
    let o = predyn(&["solve", "min_time", "--guess", a, "--quiet", "--out", c]);
    assert_error(
        &o,
        "problem 'min_time': the starting solution is of problem 'brachistochrone', not 'min_time'",
    );
    let o = predyn(&["solve", "min_time", "-n", "10,0", "--quiet", "--out", c]);
    assert_error(&o, "--intervals must be between 1 and 20000, got 0");
    for args in [
        &["-n", "10,40", "--direct"][..],
        &["--guess", a, "--direct"],
    ] {
        let o = predyn(&[&["solve", "brachistochrone", "--quiet", "--out", c], args].concat());
        assert_error(
            &o,
            "--direct solves one mesh from the problem's guess: it does not take a list of meshes or --guess",
        );
    }
}

/// One mesh at least twice as fine as the problem's default (brachistochrone: HS N = 50) is
/// solved from the default mesh's solution, to the optimum of the solve from the guess that
/// `--direct` asks for; a mesh less fine is solved directly.
#[test]
fn a_fine_mesh_starts_from_the_default_mesh_unless_direct() {
    let tmp = TempDir::new("default-sequence");
    let solve = |n: &str, direct: bool, dir: &str| {
        let d = tmp.join(dir);
        let mut args = vec!["solve", "brachistochrone", "-n", n, "--quiet", "--out"];
        args.push(d.to_str().unwrap());
        if direct {
            args.push("--direct");
        }
        let o = predyn(&args);
        assert_eq!(o.status.code(), Some(0), "{}{}", stdout(&o), stderr(&o));
        (stdout(&o), Solution::read(&d).unwrap())
    };
    let (out, seq) = solve("100", false, "seq");
    assert!(
        out.contains("solved before, in order: hs N = 50 (Converged, "),
        "{out}"
    );
    let (_, direct) = solve("100", true, "direct");
    let (_, finer) = solve("99", false, "finer");
    assert_eq!(
        (seq.stages.len(), direct.stages.len(), finer.stages.len()),
        (1, 0, 0)
    );
    assert!(
        (seq.objective - direct.objective).abs() < 1e-9,
        "{} from N = 50, {} from the guess",
        seq.objective,
        direct.objective
    );
    assert!(
        seq.iterations < direct.iterations,
        "{} iterations from N = 50, {} from the guess",
        seq.iterations,
        direct.iterations
    );
}

#[test]
fn show_rejects_missing_truncated_and_garbled_solutions() {
    let tmp = TempDir::new("show");
    let dir = tmp.join("good");
    assert!(solve_block_move(&dir).status.success());
    let good = std::fs::read_to_string(dir.join("solution.json")).unwrap();

    let missing = tmp.join("missing");
    assert_error(
        &predyn(&["show", missing.to_str().unwrap()]),
        &format!(
            "cannot read {}: No such file or directory (os error 2)",
            missing.display()
        ),
    );

    // Each bad file: its text and the reason `show` must give.
    let serde_reason = |text: &str| {
        serde_json::from_str::<Solution>(text)
            .unwrap_err()
            .to_string()
    };
    let truncated = good[..good.len() / 2].to_string();
    let mut value: serde_json::Value = serde_json::from_str(&good).unwrap();
    value["time"].as_array_mut().unwrap().reverse();
    let reversed = serde_json::to_string(&value).unwrap();
    let mut value: serde_json::Value = serde_json::from_str(&good).unwrap();
    value["states"].as_array_mut().unwrap().pop();
    let short_states = serde_json::to_string(&value).unwrap();
    let mut value: serde_json::Value = serde_json::from_str(&good).unwrap();
    value["objective"] = serde_json::Value::String("twelve".into());
    let wrong_type = serde_json::to_string(&value).unwrap();
    let cases = [
        (truncated.clone(), serde_reason(&truncated)),
        ("garbage".to_string(), serde_reason("garbage")),
        (String::new(), serde_reason("")),
        (wrong_type.clone(), serde_reason(&wrong_type)),
        (reversed, "its time grid is not increasing".to_string()),
        (
            short_states,
            "'states' has 40 rows for 41 time points".to_string(),
        ),
    ];
    for (k, (text, reason)) in cases.iter().enumerate() {
        let d = tmp.join(&format!("bad{k}"));
        std::fs::create_dir_all(&d).unwrap();
        let file = d.join("solution.json");
        std::fs::write(&file, text).unwrap();
        for arg in [&d, &file] {
            assert_error(
                &predyn(&["show", arg.to_str().unwrap()]),
                &format!(
                    "{} is not a valid predyn solution: {reason}",
                    file.display()
                ),
            );
        }
    }
    // The truncated case really is what an interrupted writer would leave.
    assert!(serde_reason(&truncated).contains("EOF while parsing"));
}

#[test]
fn help_exits_with_0() {
    let o = predyn(&["--help"]);
    assert_eq!(o.status.code(), Some(0));
    assert!(stdout(&o).contains("solve"));
}
