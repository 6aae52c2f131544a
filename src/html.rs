//! `report.html`: a solve as one self-contained page (no network, nothing to install), to
//! open from disk in any browser or to send to someone.
//!
//! The page holds the problem's name and statement, the solve's status, objective, KKT
//! residuals, iterations and time, its warnings and (when it failed) the violated
//! constraints, the problem's own summary, every figure inline, and, when the run has an
//! [`Animation`] (a multibody problem), the motion drawn by a small script with play/pause,
//! a time slider and the quantities at the current instant.
//!
//! [`write`] puts beside it `report.json` (the figure names, the problem's summary and the
//! animation), so that [`rebuild`] (`predyn show DIR --html`) makes the same page again from
//! `solution.json` and the files of the directory.

use crate::run::{Run, RunError};
use crate::solution::{Solution, SolutionError};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::Path;

/// A motion to animate: per instant, the polylines and rectangles to draw (in metres, y
/// up), and quantities to show at the current instant.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Animation {
    /// The instants (s), increasing.
    pub time: Vec<f64>,
    /// Drawn under every frame (floor, feet, shelf).
    pub background: Vec<Line>,
    /// `frames[k]`: what is drawn at `time[k]`.
    pub frames: Vec<Scene>,
    /// Styles of the frames' lines and rectangles, by their index in a [`Scene`].
    pub line_styles: Vec<Style>,
    pub rect_styles: Vec<Style>,
    pub quantities: Vec<Quantity>,
}

/// A polyline and its style.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Line {
    pub points: Vec<[f64; 2]>,
    pub style: Style,
}

/// Stroke colour and width (px), fill colour (`none` for none), as SVG takes them.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Style {
    pub stroke: String,
    pub width: f64,
    pub fill: String,
}

impl Style {
    pub fn line(stroke: &str, width: f64) -> Self {
        Style {
            stroke: stroke.into(),
            width,
            fill: "none".into(),
        }
    }
}

/// What is drawn at one instant: polylines (points in m) and rectangles `[x0, x1, y0, y1]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Scene {
    pub lines: Vec<Vec<[f64; 2]>>,
    pub rects: Vec<[f64; 4]>,
}

/// A value at every instant of the animation (`None` where it is undefined), with the
/// range it should stay in (shown as inside or outside it).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Quantity {
    pub name: String,
    pub unit: String,
    pub values: Vec<Option<f64>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub allowed: Option<(f64, f64)>,
}

impl Animation {
    /// Every frame, style and quantity fits the instants.
    pub fn check(&self) -> Result<(), String> {
        let n = self.time.len();
        if n < 2 || self.time.windows(2).any(|w| w[1] <= w[0] || w[0].is_nan()) {
            return Err("animation: at least two increasing instants are needed".into());
        }
        if self.frames.len() != n {
            return Err(format!(
                "animation: {} frames for {n} instants",
                self.frames.len()
            ));
        }
        for (k, f) in self.frames.iter().enumerate() {
            if f.lines.len() != self.line_styles.len() || f.rects.len() != self.rect_styles.len() {
                return Err(format!("animation: frame {k} does not match the styles"));
            }
        }
        match self.quantities.iter().find(|q| q.values.len() != n) {
            Some(q) => Err(format!(
                "animation: quantity '{}' has {} values for {n} instants",
                q.name,
                q.values.len()
            )),
            None => Ok(()),
        }
    }
}

/// What the page shows beside the solution: `report.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ReportInputs {
    /// The figures' file names, in the run's order (the SVG files of the directory).
    pub figures: Vec<String>,
    /// The problem's own summary ([`Run::report`]).
    pub text: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub animation: Option<Animation>,
}

/// The first line and the `text` block of the problem file's module documentation: what
/// the problem is, as its file states it.
pub fn statement(problem: &str) -> Option<(String, String)> {
    macro_rules! sources {
        ($($module:ident: $problem:expr,)*) => {
            [$((stringify!($module), include_str!(concat!("../problems/", stringify!($module), ".rs")))),*]
        };
    }
    let (_, source) = crate::registered_problems!(sources)
        .into_iter()
        .find(|(m, _)| *m == problem)?;
    let doc: Vec<&str> = source
        .lines()
        .take_while(|l| l.starts_with("//!"))
        .map(|l| l.trim_start_matches("//!").strip_prefix(' ').unwrap_or(""))
        .collect();
    let title = doc.first()?.to_string();
    let start = doc.iter().position(|l| l.trim() == "```text")?;
    let len = doc[start + 1..].iter().position(|l| l.trim() == "```")?;
    Some((title, doc[start + 1..start + 1 + len].join("\n")))
}

/// `&`, `<`, `>` and `"` as entities.
pub fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn row(out: &mut String, name: &str, value: String) {
    let _ = writeln!(out, "<tr><th>{name}</th><td>{}</td></tr>", escape(&value));
}

/// The status table: status, objective, KKT, iterations, time, mesh.
fn status_table(s: &Solution) -> String {
    let mut t = String::from("<table class=\"status\">\n");
    let ok = s.status.is_success();
    let _ = writeln!(
        t,
        "<tr><th>status</th><td class=\"{}\">{:?}</td></tr>",
        if ok { "pass" } else { "fail" },
        s.status
    );
    if !s.message.is_empty() {
        row(&mut t, "message", s.message.clone());
    }
    row(&mut t, "objective", format!("{:.10}", s.objective));
    let k = &s.kkt;
    row(
        &mut t,
        "KKT residuals",
        format!(
            "primal {:.1e}, dual {:.1e}, complementarity {:.1e}; largest violation {:.1e} in the problem's units",
            k.primal, k.dual, k.complementarity, k.unscaled_violation
        ),
    );
    row(
        &mut t,
        "iterations",
        format!("{} SQP, {} QP", s.iterations, s.qp_iterations),
    );
    row(&mut t, "solve time", format!("{:.3} s", s.solve_seconds));
    let mesh = match &s.spline {
        Some(_) => format!("B-splines imposed at {} points", s.time.len()),
        None => format!("{} with {} intervals", s.method.short(), s.intervals),
    };
    row(&mut t, "transcription", mesh);
    row(&mut t, "final time", format!("{:.6}", s.final_time));
    for st in &s.stages {
        row(
            &mut t,
            "earlier solve",
            format!(
                "{} N = {}: {:?}, objective {:.10}, {} iterations, {:.3} s",
                st.method.short(),
                st.intervals,
                st.status,
                st.objective,
                st.iterations,
                st.solve_seconds
            ),
        );
    }
    t.push_str("</table>\n");
    t
}

/// Warnings and, for a failed solve, the violated constraints.
fn warnings_and_violations(s: &Solution) -> String {
    let mut out = String::new();
    if !s.warnings.is_empty() {
        out.push_str("<h2>Warnings</h2>\n<ul class=\"warnings\">\n");
        for w in &s.warnings {
            let _ = writeln!(out, "<li>{}</li>", escape(w));
        }
        out.push_str("</ul>\n");
    }
    if !s.status.is_success() && !s.violations.is_empty() {
        out.push_str(
            "<h2>Violated constraints</h2>\n<table class=\"violations\">\n<tr><th>constraint</th><th>amount</th></tr>\n",
        );
        for v in &s.violations {
            let _ = writeln!(
                out,
                "<tr><td>{}</td><td>{:.3e}</td></tr>",
                escape(&v.description),
                v.amount
            );
        }
        out.push_str("</table>\n");
    }
    out
}

/// The animation's markup and its data; the script draws it.
fn animation_section(a: &Animation) -> String {
    let json = serde_json::to_string(a).expect("an animation serialises");
    // Inside a script element only `</` could end it early.
    let json = json.replace("</", "<\\/");
    let mut q = String::new();
    for (k, quantity) in a.quantities.iter().enumerate() {
        let _ = writeln!(
            q,
            "<tr><th>{}</th><td id=\"q{k}\"></td><td>{}</td><td id=\"q{k}-range\"></td></tr>",
            escape(&quantity.name),
            escape(&quantity.unit)
        );
    }
    format!(
        "<h2>Motion</h2>\n<div class=\"motion\">\n<svg id=\"scene\" xmlns=\"http://www.w3.org/2000/svg\" width=\"560\" height=\"460\"></svg>\n\
         <div class=\"controls\">\n<button id=\"play\" type=\"button\">play</button>\n\
         <input id=\"slider\" type=\"range\" min=\"{}\" max=\"{}\" step=\"any\" value=\"{}\">\n\
         <span>t = <span id=\"time\"></span> s</span>\n\
         <table class=\"quantities\">\n{q}</table>\n</div>\n</div>\n\
         <script type=\"application/json\" id=\"animation-data\">{json}</script>\n<script>\n{}</script>\n",
        a.time[0],
        a.time[a.time.len() - 1],
        a.time[0],
        include_str!("html/animation.js")
    )
}

const STYLE: &str = "body{font-family:sans-serif;max-width:1200px;margin:1em auto;padding:0 1em;color:#222}\
pre{background:#f4f4f4;padding:.6em;overflow-x:auto}table{border-collapse:collapse;margin:.5em 0}\
th,td{text-align:left;padding:.15em .8em .15em 0;vertical-align:top}.pass{color:#070;font-weight:bold}\
.fail{color:#b00;font-weight:bold}.motion{display:flex;flex-wrap:wrap;gap:1em;align-items:flex-start}\
#scene{border:1px solid #ccc;background:#fff}#slider{width:300px}figure{margin:1em 0}\
figure svg{max-width:100%;height:auto}";

/// The page of `solution` with its figures `(file name, SVG document)` and `inputs`.
pub fn report(solution: &Solution, figures: &[(String, String)], inputs: &ReportInputs) -> String {
    let s = solution;
    let mut out = String::new();
    let _ = write!(
        out,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>predyn: {}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n<h1>{}</h1>\n",
        escape(&s.problem),
        escape(&s.problem)
    );
    let summary = crate::problems::find(&s.problem).map(|e| e.summary).ok();
    if let Some(summary) = summary {
        let _ = writeln!(out, "<p>{}</p>", escape(summary));
    }
    if let Some((title, text)) = statement(&s.problem) {
        let _ = writeln!(
            out,
            "<h2>Problem</h2>\n<p>{}</p>\n<pre class=\"statement\">{}</pre>",
            escape(&title),
            escape(&text)
        );
    }
    out.push_str("<h2>Solve</h2>\n");
    out.push_str(&status_table(s));
    out.push_str(&warnings_and_violations(s));
    if !inputs.text.is_empty() {
        let _ = writeln!(
            out,
            "<h2>Summary</h2>\n<pre class=\"summary\">{}</pre>",
            escape(&inputs.text)
        );
    }
    if let Some(a) = &inputs.animation {
        out.push_str(&animation_section(a));
    }
    out.push_str("<h2>Figures</h2>\n");
    for (name, svg) in figures {
        // An SVG document's XML declaration is not allowed inside HTML.
        let body = match svg.find("<svg") {
            Some(i) => &svg[i..],
            None => svg.as_str(),
        };
        let _ = writeln!(
            out,
            "<figure>\n{body}\n<figcaption>{}</figcaption>\n</figure>",
            escape(name)
        );
    }
    out.push_str("</body>\n</html>\n");
    out
}

/// The inputs of a run's page.
pub fn inputs(run: &Run) -> ReportInputs {
    ReportInputs {
        figures: run.figures.iter().map(|(n, _)| n.clone()).collect(),
        text: run.report.clone(),
        animation: run.animation.clone(),
    }
}

/// Writes `report.json` and `report.html` of `run` into `dir`.
pub fn write(run: &Run, dir: &Path) -> Result<(), RunError> {
    let inputs = inputs(run);
    let json = serde_json::to_string_pretty(&inputs).expect("report inputs serialise");
    crate::solution::write_atomic(&dir.join("report.json"), json.as_bytes())?;
    let page = report(&run.solution, &run.figures, &inputs);
    crate::solution::write_atomic(&dir.join("report.html"), page.as_bytes())?;
    Ok(())
}

/// Makes `report.html` of the solution directory `dir` again from its `solution.json`,
/// `report.json` and figures, and writes it there; returns its path. Without a
/// `report.json` (a directory of an older predyn), the page has the directory's SVG files
/// in name order and no problem summary or animation.
pub fn rebuild(dir: &Path) -> Result<std::path::PathBuf, RunError> {
    let solution = Solution::read(dir)?;
    let read = |name: &str| {
        let path = dir.join(name);
        std::fs::read_to_string(&path).map_err(|source| SolutionError::Read { path, source })
    };
    let inputs = match read("report.json") {
        Ok(text) => {
            serde_json::from_str::<ReportInputs>(&text).map_err(|e| SolutionError::Invalid {
                path: dir.join("report.json"),
                reason: e.to_string(),
            })?
        }
        Err(_) => {
            let mut figures: Vec<String> = std::fs::read_dir(dir)
                .map_err(|source| SolutionError::Read {
                    path: dir.to_path_buf(),
                    source,
                })?
                .filter_map(|e| e.ok())
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| n.ends_with(".svg"))
                .collect();
            figures.sort();
            ReportInputs {
                figures,
                text: String::new(),
                animation: None,
            }
        }
    };
    if let Some(a) = &inputs.animation {
        a.check().map_err(|reason| SolutionError::Invalid {
            path: dir.join("report.json"),
            reason,
        })?;
    }
    let mut figures = Vec::new();
    for name in &inputs.figures {
        figures.push((name.clone(), read(name)?));
    }
    let path = dir.join("report.html");
    let page = report(&solution, &figures, &inputs);
    crate::solution::write_atomic(&path, page.as_bytes())?;
    Ok(path)
}
