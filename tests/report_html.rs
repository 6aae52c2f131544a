//! `report.html`: what the page holds (any problem, a failed solve), that `predyn show DIR
//! --html` makes the same page again, and — in headless Chromium, driven through the
//! DevTools protocol — that the lift's animation plays, that its slider sets the time and
//! the quantities, that the scene at two times differs, and that the page logs no error.
//!
//! The browser test needs Debian's `chromium`: it is `#[ignore]`d in a plain `cargo test`,
//! and `.ci/run` installs Chromium and runs it with `--ignored`.

mod common;

use common::{TempDir, predyn, quiet_options, stderr};
use predyn::Method;
use predyn::problems::{self, lifting};
use predyn::run;
use serde_json::{Value, json};
use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

#[test]
fn the_page_holds_the_solve_and_its_figures_and_nothing_from_outside() {
    let tmp = TempDir::new("html");
    let dir = tmp.join("out");
    let o = predyn(&[
        "solve",
        "block_move",
        "--quiet",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let page = std::fs::read_to_string(dir.join("report.html")).unwrap();
    let s = predyn::solution::Solution::read(&dir).unwrap();
    for needle in [
        "<h1>block_move</h1>".to_string(),
        // The problem file's statement.
        "minimise    ∫₀¹ u² dt".into(),
        "<td class=\"pass\">Converged</td>".into(),
        format!("{:.10}", s.objective),
        format!("primal {:.1e}", s.kkt.primal),
        format!("{} SQP, {} QP", s.iterations, s.qp_iterations),
        "<figcaption>trajectory.svg</figcaption>".into(),
    ] {
        assert!(page.contains(&needle), "{needle} missing from the page");
    }
    let svg = std::fs::read_to_string(dir.join("trajectory.svg")).unwrap();
    assert!(
        page.contains(&svg[svg.find("<svg").unwrap()..]),
        "the figure inline"
    );
    assert!(
        !page.contains("animation-data"),
        "block_move has no motion to animate"
    );
    // Self-contained: nothing is loaded from anywhere.
    for outside in ["src=", "href=", "@import", "url("] {
        assert!(
            !page.contains(outside),
            "the page refers outside: {outside}"
        );
    }
}

#[test]
fn a_failed_solve_shows_its_violated_constraints_and_warnings() {
    let entry = problems::find("lifting").unwrap();
    let mut opts = quiet_options(Method::HermiteSimpson, 5);
    opts.solve.sqp.max_iter = 1;
    let run = (entry.run)(&opts).unwrap();
    assert!(!run.solution.status.is_success());
    assert!(!run.solution.violations.is_empty() && !run.solution.warnings.is_empty());
    let inputs = predyn::html::inputs(&run);
    let page = predyn::html::report(&run.solution, &run.figures, &inputs);
    assert!(page.contains("<h2>Violated constraints</h2>"));
    assert!(page.contains(&format!(
        "<td class=\"fail\">{:?}</td>",
        run.solution.status
    )));
    for v in &run.solution.violations {
        assert!(page.contains(&predyn::html::escape(&v.description)));
    }
    for w in &run.solution.warnings {
        assert!(page.contains(&predyn::html::escape(w)));
    }
    assert!(
        page.contains("id=\"animation-data\""),
        "a failed lift still moves"
    );
}

#[test]
fn show_html_rebuilds_the_page_the_solve_wrote() {
    let tmp = TempDir::new("rebuild");
    let dir = tmp.join("out");
    let o = predyn(&[
        "solve",
        "lifting",
        "-n",
        "10",
        "--quiet",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(o.status.code() == Some(0) || o.status.code() == Some(2));
    let written = std::fs::read_to_string(dir.join("report.html")).unwrap();
    assert!(
        written.contains("lifting: balance and feasibility"),
        "the summary"
    );
    std::fs::remove_file(dir.join("report.html")).unwrap();
    let shown = predyn(&["show", dir.to_str().unwrap(), "--html"]);
    assert!(shown.status.success(), "{}", stderr(&shown));
    let rebuilt = std::fs::read_to_string(dir.join("report.html")).unwrap();
    assert!(
        rebuilt == written,
        "show --html writes the page the solve wrote"
    );
    // A changed figure is what the rebuilt page shows.
    let svg = dir.join("balance.svg");
    let changed = std::fs::read_to_string(&svg)
        .unwrap()
        .replace("</svg>", "<!-- edited --></svg>");
    std::fs::write(&svg, changed).unwrap();
    let shown = predyn(&[
        "show",
        dir.join("solution.json").to_str().unwrap(),
        "--html",
    ]);
    assert!(shown.status.success(), "{}", stderr(&shown));
    let rebuilt = std::fs::read_to_string(dir.join("report.html")).unwrap();
    assert!(rebuilt.contains("<!-- edited -->"));
}

/// A minimal client of Chromium's DevTools protocol over its WebSocket (text frames, as the
/// protocol uses them), enough to evaluate scripts and take screenshots.
struct DevTools {
    stream: TcpStream,
    next: u64,
    session: Option<String>,
    events: Vec<Value>,
}

impl DevTools {
    fn connect(ws_url: &str) -> Self {
        let rest = ws_url.strip_prefix("ws://").expect("a ws:// address");
        let (host, path) = rest.split_at(rest.find('/').unwrap());
        let mut stream = TcpStream::connect(host).expect("Chromium's DevTools port");
        stream
            .set_read_timeout(Some(Duration::from_secs(60)))
            .unwrap();
        write!(
            stream,
            "GET {path} HTTP/1.1\r\nHost: {host}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n\
             Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n"
        )
        .unwrap();
        // The response header, byte by byte: nothing else comes before a request.
        let mut head = Vec::new();
        let mut b = [0u8; 1];
        while !head.ends_with(b"\r\n\r\n") {
            stream.read_exact(&mut b).unwrap();
            head.push(b[0]);
        }
        let head = String::from_utf8_lossy(&head);
        assert!(head.starts_with("HTTP/1.1 101"), "no WebSocket: {head}");
        DevTools {
            stream,
            next: 0,
            session: None,
            events: Vec::new(),
        }
    }

    fn send(&mut self, text: &str) {
        let data = text.as_bytes();
        let mut frame = vec![0x81u8];
        match data.len() {
            n if n < 126 => frame.push(0x80 | n as u8),
            n if n < 65536 => {
                frame.push(0x80 | 126);
                frame.extend((n as u16).to_be_bytes());
            }
            n => {
                frame.push(0x80 | 127);
                frame.extend((n as u64).to_be_bytes());
            }
        }
        let mask = [0x12u8, 0x34, 0x56, 0x78];
        frame.extend(mask);
        frame.extend(data.iter().enumerate().map(|(i, b)| b ^ mask[i % 4]));
        self.stream.write_all(&frame).unwrap();
    }

    /// One message, its fragments joined.
    fn receive(&mut self) -> Value {
        let mut message = Vec::new();
        loop {
            let mut h = [0u8; 2];
            self.stream.read_exact(&mut h).expect("a DevTools message");
            let len = match h[1] & 0x7f {
                126 => {
                    let mut l = [0u8; 2];
                    self.stream.read_exact(&mut l).unwrap();
                    u16::from_be_bytes(l) as usize
                }
                127 => {
                    let mut l = [0u8; 8];
                    self.stream.read_exact(&mut l).unwrap();
                    u64::from_be_bytes(l) as usize
                }
                n => n as usize,
            };
            let mut payload = vec![0u8; len];
            self.stream.read_exact(&mut payload).unwrap();
            assert_ne!(h[0] & 0x0f, 8, "Chromium closed the connection");
            message.extend(payload);
            if h[0] & 0x80 != 0 {
                return serde_json::from_slice(&message).expect("a JSON message");
            }
        }
    }

    /// Calls `method` (in the attached page's session, once there is one) and returns its
    /// result; events that come meanwhile are kept.
    fn call(&mut self, method: &str, params: Value) -> Value {
        self.next += 1;
        let mut msg = json!({ "id": self.next, "method": method, "params": params });
        if let Some(s) = &self.session {
            msg["sessionId"] = json!(s);
        }
        self.send(&msg.to_string());
        loop {
            let m = self.receive();
            if m["id"] == json!(self.next) {
                assert!(m.get("error").is_none(), "{method}: {m}");
                return m["result"].clone();
            }
            self.events.push(m);
        }
    }

    /// The value of a script in the page.
    fn eval(&mut self, script: &str) -> Value {
        let r = self.call(
            "Runtime.evaluate",
            json!({ "expression": script, "returnByValue": true, "awaitPromise": true }),
        );
        assert!(r.get("exceptionDetails").is_none(), "{script}: {r}");
        r["result"]["value"].clone()
    }

    /// A PNG (base64) of the page area `clip`.
    fn screenshot(&mut self, clip: &Value) -> String {
        let r = self.call(
            "Page.captureScreenshot",
            json!({ "format": "png", "clip": clip, "captureBeyondViewport": true }),
        );
        r["data"].as_str().expect("screenshot data").to_string()
    }

    /// Errors the page reported: exceptions, console errors and error log entries.
    fn errors(&self) -> Vec<String> {
        self.events
            .iter()
            .filter(|e| {
                let m = e["method"].as_str().unwrap_or("");
                m == "Runtime.exceptionThrown"
                    || (m == "Runtime.consoleAPICalled" && e["params"]["type"] == "error")
                    || (m == "Log.entryAdded" && e["params"]["entry"]["level"] == "error")
            })
            .map(|e| e["params"].to_string())
            .collect()
    }
}

/// Chromium headless with a DevTools port, and the address of its browser endpoint.
fn chromium(profile: &std::path::Path) -> (Child, String) {
    let mut child = Command::new("chromium")
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--window-size=1000,1600",
            "--remote-debugging-port=0",
            "about:blank",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("Debian's chromium (apt-get install chromium)");
    let err = child.stderr.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    // Chromium keeps writing to stderr (D-Bus noise): read it all, pass on the address.
    std::thread::spawn(move || {
        for line in BufReader::new(err).lines().map_while(Result::ok) {
            if let Some(i) = line.find("ws://") {
                let _ = tx.send(line[i..].trim().to_string());
            }
        }
    });
    let url = rx
        .recv_timeout(Duration::from_secs(60))
        .expect("Chromium prints its DevTools address");
    (child, url)
}

#[test]
#[ignore = "needs Debian's chromium; .ci/run installs it and runs this test"]
fn the_motion_plays_and_the_slider_sets_the_time_in_chromium() {
    let tmp = TempDir::new("chromium");
    let lift = lifting::Lifting::new(Default::default());
    let mut run = run::solve(&lift, &quiet_options(Method::HermiteSimpson, 10)).unwrap();
    lifting::report::extend(&lift, &mut run).unwrap();
    let dir = tmp.join("out");
    std::fs::create_dir_all(&dir).unwrap();
    run::write(&run, &dir).unwrap();
    let anim = run.animation.clone().unwrap();

    let (mut child, url) = chromium(&tmp.join("profile"));
    let mut dt = DevTools::connect(&url);
    let target = dt.call("Target.createTarget", json!({ "url": "about:blank" }));
    let session = dt.call(
        "Target.attachToTarget",
        json!({ "targetId": target["targetId"], "flatten": true }),
    );
    dt.session = session["sessionId"].as_str().map(String::from);
    for domain in ["Page.enable", "Runtime.enable", "Log.enable"] {
        dt.call(domain, json!({}));
    }
    let page = format!("file://{}", dir.join("report.html").display());
    dt.call("Page.navigate", json!({ "url": page }));
    let start = Instant::now();
    while dt.eval("document.readyState === 'complete' && window.predynReport !== undefined")
        != json!(true)
    {
        assert!(start.elapsed() < Duration::from_secs(30), "the page loads");
        std::thread::sleep(Duration::from_millis(50));
    }
    assert_eq!(dt.eval("predynReport.time()").as_f64(), Some(0.0));

    // Play runs the motion in real time; pause stops it.
    dt.eval("document.getElementById('play').click()");
    std::thread::sleep(Duration::from_millis(700));
    assert_eq!(dt.eval("predynReport.playing()"), json!(true));
    assert_eq!(
        dt.eval("document.getElementById('play').textContent"),
        json!("pause")
    );
    dt.eval("document.getElementById('play').click()");
    let t = dt.eval("predynReport.time()").as_f64().unwrap();
    assert!(t > 0.2 && t < 1.2, "it played to t = {t} s in 0.7 s");
    std::thread::sleep(Duration::from_millis(200));
    assert_eq!(
        dt.eval("predynReport.time()").as_f64().unwrap(),
        t,
        "paused"
    );

    // The slider sets the time, and the quantities are those of that instant.
    let set = |dt: &mut DevTools, t: f64| {
        dt.eval(&format!(
            "(() => {{ const s = document.getElementById('slider'); s.value = {t}; \
             s.dispatchEvent(new Event('input')); }})()"
        ));
        // Two frames, so that what was drawn is on the screen.
        dt.eval("new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))");
    };
    let clip = dt.eval(
        "(() => { const r = document.getElementById('scene').getBoundingClientRect(); \
         return { x: r.x + window.scrollX, y: r.y + window.scrollY, width: r.width, \
         height: r.height, scale: 1 }; })()",
    );
    let k = 36; // an instant of the animation
    let tk = anim.time[k];
    set(&mut dt, tk);
    assert_eq!(dt.eval("predynReport.time()").as_f64().unwrap(), tk);
    assert_eq!(
        dt.eval("document.getElementById('time').textContent"),
        json!(format!("{tk:.3}"))
    );
    for (i, q) in anim.quantities.iter().enumerate() {
        assert_eq!(
            dt.eval(&format!("predynReport.quantity({i})")),
            json!(format!("{:.4}", q.values[k].unwrap())),
            "{} at t = {tk}",
            q.name
        );
    }
    let early = dt.screenshot(&clip);
    set(&mut dt, 1.0);
    let late = dt.screenshot(&clip);
    assert_ne!(early, late, "the scene at t = {tk} s and t = 1 s differ");
    set(&mut dt, tk);
    assert_eq!(
        dt.screenshot(&clip),
        early,
        "the same instant draws the same scene"
    );

    let in_page = dt.eval("predynReport.errors");
    let errors = dt.errors();
    let _ = child.kill();
    let _ = child.wait();
    assert_eq!(in_page, json!([]), "errors caught by the page");
    assert!(errors.is_empty(), "the page logged errors: {errors:?}");
}
