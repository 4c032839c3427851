//! The stick-figure animation (`animation.svg`) that `re-gait optimize --out` and `re-gait export`
//! write: read back by independent programs and checked against the walk it shows.
//!
//! The SVG is parsed by an XML parser (`roxmltree`), so it must be well-formed XML; the drawn link
//! positions are compared with Pinocchio's forward kinematics (`tests/peers/pin_check.py`) of the
//! same instants of `walk.csv`, run in the peers' venv:
//!
//! ```text
//! RE_GAIT_PYTHON="$(tests/peers/setup_venv.sh | tail -n1)" cargo test --test animation -- --include-ignored
//! ```
//!
//! (a plain `cargo test` ignores these tests).

mod common;

use common::{BIN, TempDir, checked_in_urdf, output_ok, pin_check};
use re_gait::app::gait_file::GaitFile;
use serde_json::{Value, json};
use std::collections::BTreeMap;
use std::process::Command;
use std::sync::OnceLock;

/// Steps of the walk in walk.csv (`WALK_STEPS` of the binary).
const STEPS: f64 = 10.0;
/// Rounding to 0.1 px plus float noise.
const PX_TOL: f64 = 0.11;

/// One drawn element, as the XML reader saw it.
struct Element {
    tag: String,
    id: String,
    attrs: BTreeMap<String, String>,
    text: String,
    animations: Vec<BTreeMap<String, String>>,
}

impl Element {
    fn attr(&self, name: &str) -> &str {
        self.attrs
            .get(name)
            .unwrap_or_else(|| panic!("{} {:?} has no {name}", self.tag, self.id))
    }

    fn animation(&self, attribute: &str) -> &BTreeMap<String, String> {
        self.animations
            .iter()
            .find(|a| a.get("attributeName").map(String::as_str) == Some(attribute))
            .unwrap_or_else(|| panic!("{} {:?} has no animation of {attribute}", self.tag, self.id))
    }

    /// The points of every frame of an animated polyline or polygon.
    fn frames(&self) -> Vec<Vec<(f64, f64)>> {
        self.animation("points")["values"]
            .split(';')
            .map(points)
            .collect()
    }
}

fn points(s: &str) -> Vec<(f64, f64)> {
    s.split_whitespace()
        .map(|p| {
            let (x, y) = p
                .split_once(',')
                .unwrap_or_else(|| panic!("bad point {p:?}"));
            (num(x), num(y))
        })
        .collect()
}

fn num(s: &str) -> f64 {
    s.trim()
        .parse()
        .unwrap_or_else(|e| panic!("not a number: {s:?} ({e})"))
}

/// What `re-gait optimize` wrote, and the animation as read back.
struct Run {
    dir: TempDir,
    svg_bytes: usize,
    root: BTreeMap<String, String>,
    elements: Vec<Element>,
    /// walk.csv: header and rows.
    header: Vec<String>,
    rows: Vec<Vec<f64>>,
    gait: GaitFile,
}

impl Run {
    fn root_num(&self, name: &str) -> f64 {
        num(self
            .root
            .get(name)
            .unwrap_or_else(|| panic!("<svg> has no {name}")))
    }

    fn frames(&self) -> usize {
        self.root_num("data-frames") as usize
    }

    fn element(&self, id: &str) -> &Element {
        self.elements
            .iter()
            .find(|e| e.id == id)
            .unwrap_or_else(|| panic!("no element with id {id:?}"))
    }

    /// (px per m, origin x, origin y) of a panel.
    fn panel(&self, view: &str) -> (f64, f64, f64) {
        let g = self.element(view);
        let (ox, oy) = points(g.attr("data-origin-px"))[0];
        (num(g.attr("data-px-per-m")), ox, oy)
    }

    fn strokes(&self, view: &str) -> Vec<&Element> {
        let prefix = format!("{view}-stroke-");
        self.elements
            .iter()
            .filter(|e| e.id.starts_with(&prefix))
            .collect()
    }

    /// The phase label shown at each frame, from the discrete visibility animations.
    fn phases(&self) -> Vec<String> {
        let n = self.frames();
        let mut out = vec![String::new(); n];
        for e in self
            .elements
            .iter()
            .filter(|e| e.attrs.contains_key("data-phase"))
        {
            let a = e.animation("visibility");
            assert_eq!(a["calcMode"], "discrete", "phase label {:?}", e.text);
            let values: Vec<&str> = a["values"].split(';').collect();
            let times: Vec<f64> = a["keyTimes"].split(';').map(num).collect();
            assert_eq!(values.len(), times.len());
            for (k, slot) in out.iter_mut().enumerate() {
                let at = k as f64 / (n - 1) as f64;
                let i = times.iter().rposition(|&t| t <= at + 1e-9).unwrap_or(0);
                if values[i] == "visible" {
                    assert!(slot.is_empty(), "two phase labels visible at frame {k}");
                    *slot = e.text.clone();
                }
            }
        }
        out
    }

    /// The walk.csv row at frame `k`.
    fn row(&self, k: usize) -> &[f64] {
        let t = self.root_num("data-t0-s") + k as f64 / self.root_num("data-fps");
        let t0 = self.rows[0][0];
        let i = ((t - t0) / 0.001).round() as usize;
        let row = &self.rows[i.min(self.rows.len() - 1)];
        assert!((row[0] - t).abs() < 1e-6, "frame {k} at t = {t}: no row");
        row
    }

    fn column(&self, name: &str) -> usize {
        self.header
            .iter()
            .position(|h| h == name)
            .unwrap_or_else(|| panic!("walk.csv has no column {name}"))
    }
}

/// The `<svg>` element's attributes, and every element with an id, `data-phase` or `data-frame`
/// with its `<animate>` children; panics if the document is not well-formed SVG.
fn read_svg(text: &str) -> (BTreeMap<String, String>, Vec<Element>) {
    let doc = roxmltree::Document::parse(text)
        .unwrap_or_else(|e| panic!("animation.svg is not well-formed XML: {e}"));
    let root = doc.root_element();
    assert!(
        root.has_tag_name(("http://www.w3.org/2000/svg", "svg")),
        "root element is {:?}, not an SVG <svg>",
        root.tag_name()
    );
    let attrs = |n: roxmltree::Node| -> BTreeMap<String, String> {
        n.attributes()
            .map(|a| (a.name().to_string(), a.value().to_string()))
            .collect()
    };
    let elements = root
        .descendants()
        .filter(|n| {
            n.is_element()
                && ["id", "data-phase", "data-frame"]
                    .iter()
                    .any(|a| n.has_attribute(*a))
        })
        .map(|n| Element {
            tag: n.tag_name().name().to_string(),
            id: n.attribute("id").unwrap_or_default().to_string(),
            attrs: attrs(n),
            text: n.text().unwrap_or_default().trim().to_string(),
            animations: n
                .children()
                .filter(|c| c.has_tag_name("animate"))
                .map(attrs)
                .collect(),
        })
        .collect();
    (attrs(root), elements)
}

fn run() -> &'static Run {
    static RUN: OnceLock<Run> = OnceLock::new();
    RUN.get_or_init(|| {
        let dir = TempDir::new("opt");
        output_ok(
            Command::new(BIN)
                .args(["optimize", "--iterations", "2", "--quiet", "--out"])
                .arg(dir.path()),
            "optimize",
        );
        let svg = dir.join("animation.svg");
        let svg_bytes = std::fs::metadata(&svg)
            .unwrap_or_else(|e| panic!("optimize wrote no animation.svg: {e}"))
            .len() as usize;
        let text = std::fs::read_to_string(&svg).expect("animation.svg");
        let (root, elements) = read_svg(&text);
        let csv = std::fs::read_to_string(dir.join("walk.csv")).expect("walk.csv");
        let mut lines = csv.lines();
        let header = lines
            .next()
            .expect("header")
            .split(',')
            .map(String::from)
            .collect();
        let rows = lines.map(|l| l.split(',').map(num).collect()).collect();
        let gait = GaitFile::from_yaml(&std::fs::read_to_string(dir.join("gait.yaml")).unwrap())
            .expect("gait.yaml");
        Run {
            dir,
            svg_bytes,
            root,
            elements,
            header,
            rows,
            gait,
        }
    })
}

#[test]
#[ignore = "needs the peers: bash tests/run_all.sh"]
fn one_frame_per_25th_of_a_second_of_the_whole_walk_in_one_shared_duration() {
    let r = run();
    assert!(
        r.svg_bytes < 2_000_000,
        "animation.svg is {} bytes",
        r.svg_bytes
    );
    let fps = r.root_num("data-fps");
    assert!((24.0..=30.0).contains(&fps), "fps {fps}");
    let (t_first, t_last) = (r.rows[0][0], r.rows[r.rows.len() - 1][0]);
    let n = r.frames();
    assert_eq!(n, ((t_last - t_first) * fps + 1e-6).floor() as usize + 1);
    let duration = r.root_num("data-duration-s");
    assert!(
        ((n - 1) as f64 / fps - duration).abs() < 1e-9,
        "duration {duration}"
    );
    assert!((r.root_num("data-t0-s") - t_first).abs() < 1e-9);

    let mut animations = 0;
    for e in &r.elements {
        for a in &e.animations {
            animations += 1;
            assert_eq!(num(a["dur"].trim_end_matches('s')), duration, "{}", e.id);
            assert_eq!(a["repeatCount"], "indefinite", "{}", e.id);
            if a.get("calcMode").map(String::as_str) != Some("discrete") {
                assert_eq!(
                    a["values"].split(';').count(),
                    n,
                    "{} {:?}",
                    e.id,
                    a["attributeName"]
                );
            }
        }
    }
    assert!(animations > 20, "only {animations} animations");
    // One time label per frame, showing the frame's time.
    let times: Vec<&Element> = r
        .elements
        .iter()
        .filter(|e| e.attrs.contains_key("data-frame"))
        .collect();
    assert_eq!(times.len(), n);
    for k in [0, n / 2, n - 1] {
        let label = format!("t = {:.2} s", r.row(k)[0]);
        assert_eq!(times[k].text, label);
    }
    // Both panels, both legs, both arms and the head are drawn in each.
    for view in ["side", "front"] {
        let links: Vec<&str> = r
            .strokes(view)
            .iter()
            .flat_map(|e| e.attr("data-links").split(' '))
            .collect();
        for l in [
            "left_sole",
            "right_sole",
            "left_forearm:tip",
            "right_forearm:tip",
            "head:tip",
            "torso",
        ] {
            assert!(links.contains(&l), "{view}: {l} is not drawn: {links:?}");
        }
    }
}

/// The largest distance any corner of a polygon moves over `frames`, px.
fn travel(shape: &[Vec<(f64, f64)>], frames: &[usize]) -> f64 {
    let a = &shape[frames[0]];
    frames
        .iter()
        .flat_map(|&k| {
            shape[k]
                .iter()
                .zip(a)
                .map(|(p, q)| (p.0 - q.0).hypot(p.1 - q.1))
        })
        .fold(0.0, f64::max)
}

#[test]
#[ignore = "needs the peers: bash tests/run_all.sh"]
fn the_stance_sole_stays_put_while_the_swing_sole_moves() {
    let r = run();
    let phases = r.phases();
    assert!(
        phases.iter().all(|p| !p.is_empty()),
        "a frame without a phase label"
    );
    let mut checked = BTreeMap::new();
    for (stance, swing) in [("left", "right"), ("right", "left")] {
        let label = format!("single support on the {stance} foot");
        // Runs of consecutive frames in this phase.
        let mut runs: Vec<Vec<usize>> = Vec::new();
        for (k, p) in phases.iter().enumerate() {
            if *p == label {
                match runs.last_mut() {
                    Some(run) if run.last() == Some(&(k - 1)) => run.push(k),
                    _ => runs.push(vec![k]),
                }
            }
        }
        let runs: Vec<Vec<usize>> = runs.into_iter().filter(|r| r.len() >= 3).collect();
        assert!(
            runs.len() >= 4,
            "{label}: only {} runs of 3+ frames",
            runs.len()
        );
        for run in &runs {
            for view in ["side", "front"] {
                let still = travel(&r.element(&format!("{view}-sole-{stance}")).frames(), run);
                assert!(
                    still <= 0.2,
                    "{view} view, {label}, frames {:?}: the stance sole moves {still} px",
                    (run[0], run[run.len() - 1])
                );
            }
            let moved = travel(&r.element(&format!("side-sole-{swing}")).frames(), run);
            assert!(
                moved > 5.0,
                "{label}, frames {:?}: the swing sole moves only {moved} px",
                (run[0], run[run.len() - 1])
            );
        }
        checked.insert(stance, runs.len());
    }
    assert_eq!(checked.len(), 2);
}

/// Pinocchio's world position of each named frame at walk.csv's row for each of `frames`.
fn pinocchio(r: &Run, frames: &[usize], links: &[String]) -> Vec<BTreeMap<String, [f64; 3]>> {
    let c = |n: &str| r.column(n);
    let states: Vec<Value> = frames
        .iter()
        .map(|&k| {
            let row = r.row(k);
            let q: serde_json::Map<String, Value> = r
                .gait
                .joint_names
                .iter()
                .map(|j| (j.clone(), json!(row[c(j)])))
                .collect();
            json!({
                "base_pos": [row[c("base_x")], row[c("base_y")], row[c("base_z")]],
                "base_quat": [row[c("base_qw")], row[c("base_qx")], row[c("base_qy")], row[c("base_qz")]],
                "q": q,
            })
        })
        .collect();
    let request = json!({
        "urdf": checked_in_urdf("robo_erectus.urdf"),
        "frames": links,
        "states": states,
    });
    let v = pin_check(&request, r.dir.path(), "pin");
    v["results"]
        .as_array()
        .expect("results")
        .iter()
        .map(|res| {
            links
                .iter()
                .map(|l| {
                    let p = &res["frames"][l]["pos"];
                    let f = |i: usize| p[i].as_f64().expect("position");
                    (l.clone(), [f(0), f(1), f(2)])
                })
                .collect()
        })
        .collect()
}

#[test]
#[ignore = "needs the peers: bash tests/run_all.sh"]
fn every_drawn_joint_is_where_pinocchio_puts_that_link() {
    let r = run();
    let n = r.frames();
    let frames = [0, n / 3, n / 2, 2 * n / 3, n - 1];
    let mut links: Vec<String> = r
        .strokes("side")
        .iter()
        .flat_map(|e| e.attr("data-links").split(' '))
        .filter(|l| !l.contains(':'))
        .map(String::from)
        .collect();
    links.sort();
    links.dedup();
    assert!(links.len() >= 20, "{links:?}");
    let fk = pinocchio(r, &frames, &links);
    let mut compared = 0;
    for view in ["side", "front"] {
        let (s, ox, oy) = r.panel(view);
        for e in r.strokes(view) {
            let names: Vec<&str> = e.attr("data-links").split(' ').collect();
            let drawn = e.frames();
            for (i, &k) in frames.iter().enumerate() {
                assert_eq!(drawn[k].len(), names.len(), "{}", e.id);
                for (p, name) in drawn[k].iter().zip(&names) {
                    let Some(w) = fk[i].get(*name) else { continue };
                    let across = if view == "side" { w[0] } else { w[1] };
                    let want = (ox + s * across, oy - s * w[2]);
                    assert!(
                        (p.0 - want.0).abs() <= PX_TOL && (p.1 - want.1).abs() <= PX_TOL,
                        "{view} view, frame {k}, {name}: drawn at {p:?}, Pinocchio says {want:?}"
                    );
                    compared += 1;
                }
            }
        }
    }
    assert!(compared > 200, "only {compared} points compared");

    // The standing frame: the drawn hip-to-sole height is the standing leg length, in px per m.
    let (s, _, _) = r.panel("side");
    let leg = r
        .strokes("side")
        .into_iter()
        .find(|e| e.attr("data-links").ends_with("left_sole"))
        .expect("the left leg");
    let names: Vec<&str> = leg.attr("data-links").split(' ').collect();
    let at = |name: &str| names.iter().position(|n| *n == name).expect(name);
    let first = &leg.frames()[0];
    let drawn_m = (first[at("left_sole")].1 - first[at("left_thigh")].1) / s;
    let fk_m = fk[0]["left_thigh"][2] - fk[0]["left_sole"][2];
    assert!(
        (drawn_m - fk_m).abs() <= PX_TOL / s,
        "standing hip-to-sole: drawn {drawn_m} m, Pinocchio {fk_m} m"
    );
    assert!((0.2..0.3).contains(&fk_m), "standing leg length {fk_m} m");
}

#[test]
#[ignore = "needs the peers: bash tests/run_all.sh"]
fn the_figure_advances_by_the_walk_length() {
    let r = run();
    let (s, _, _) = r.panel("side");
    let pelvis = r
        .strokes("side")
        .into_iter()
        .find(|e| e.attr("data-links").starts_with("pelvis "))
        .expect("a stroke from the pelvis");
    let frames = pelvis.frames();
    let advance = (frames[frames.len() - 1][0].0 - frames[0][0].0) / s;
    let length = r.gait.spec.step_length_m;
    let expected = length * STEPS;
    assert!(
        (advance - expected).abs() <= 0.25 * expected,
        "the pelvis advances {advance} m; {STEPS} steps of {length} m"
    );
    let bx = r.column("base_x");
    let csv = r.row(r.frames() - 1)[bx] - r.row(0)[bx];
    assert!(
        (advance - csv).abs() <= 2.0 * PX_TOL / s,
        "drawn advance {advance} m, walk.csv's base_x {csv} m"
    );
    // The scale bar is 0.1 m at the declared scale.
    let bar = r.element("scale-bar");
    assert!((num(bar.attr("data-length-px")) - 0.1 * s).abs() <= 0.06);
}

#[test]
#[ignore = "needs the peers: bash tests/run_all.sh"]
fn export_writes_the_same_animation() {
    let r = run();
    let dir = TempDir::new("export");
    output_ok(
        Command::new(BIN)
            .arg("export")
            .arg(r.dir.join("gait.yaml"))
            .arg("--out")
            .arg(dir.path()),
        "export",
    );
    let a = std::fs::read(r.dir.join("animation.svg")).expect("optimize's animation");
    let b = std::fs::read(dir.join("animation.svg")).expect("export wrote no animation.svg");
    assert!(a == b, "export's animation.svg differs from optimize's");
}
