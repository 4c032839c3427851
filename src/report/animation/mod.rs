//! The walk as a stick-figure animation: a self-contained SVG 1.1 document that plays in any
//! browser by SMIL `<animate>` alone (no script), looping indefinitely.
//!
//! Two panels at one scale, side by side: the side view (x forward to the right, z up, seen from
//! the robot's right) and the front view (y, the robot's left, to the right, z up, seen from
//! ahead). In each: the floor, the stick figure, the soles, the ZMP as a dot on the floor and the
//! centre of mass with its ground projection; above them the gait time and the support phase;
//! below them a legend and a 0.1 m scale bar. The camera does not move, so the figure walks across
//! the side panel.
//!
//! The stick figure comes from the kinematic tree alone, so any URDF draws: every joint gives a
//! segment from its parent link's origin to its child link's origin (forward kinematics,
//! [`Robot::forward_kinematics`]), and the tree is cut into polylines at its branch points. A link
//! whose collision box reaches beyond its children (a forearm, a head, the torso of a model whose
//! legs hang from it) gets one more segment to the far end of that box. Links named `left…` or
//! `l_…` are drawn in one colour, `right…` or `r_…` in another, the rest in grey. The soles are the
//! feet's sole boxes ([`Feet`](crate::model::Feet), by the robot's roles), drawn as the box face
//! that looks at the camera.
//!
//! Every frame is one instant of the walk sampled at a fixed rate (default [`DEFAULT_FPS`]); each
//! animated attribute lists one value per frame over a single shared `dur` = (frames - 1) / fps, so
//! all elements of both panels stay in step. Coordinates are rounded to 0.1 px. Outside a
//! SMIL-capable viewer the first frame shows. For tests and tools the root element declares
//! `data-frames`, `data-fps`, `data-duration-s` and `data-t0-s`, each panel `data-px-per-m` and
//! `data-origin-px` (the pixel of the world origin on the floor), and each polyline `data-links`
//! (the link of each vertex; `name:tip` for a box end).

mod figure;

use super::common::{GREY, PALETTE, escape, finite_bounds, fmt_px as px, fmt_sig, hex, text_width};
use crate::gait::GaitPlan;
use crate::gait::evaluate::SampleRecord;
use crate::gait::setpoint::Phase;
use crate::model::{Feet, Placement, Robot};
use figure::{Limb, Sole, Stroke, WorldFrame, world_frames};
use nalgebra::Point3;
use plotters::style::RGBColor;
use std::fmt::Write as _;

/// Frames per second of the animation unless told otherwise.
pub const DEFAULT_FPS: f64 = 25.0;

/// Height of the panels' drawing area at most, px.
const PLOT_H: f64 = 400.0;
/// Width of both panels together at most, px.
const PLOT_W: f64 = 1100.0;
/// Empty space around the world's bounding box in each panel, m.
const PAD_M: f64 = 0.04;
const MARGIN: f64 = 20.0;
const GAP: f64 = 30.0;
/// Top of the panels, below the title, caption and labels.
const TOP: f64 = 78.0;
/// Below the panels: legend and scale bar.
const BOTTOM: f64 = 72.0;
/// Length of the scale bar, m.
const SCALE_BAR_M: f64 = 0.1;

/// Colours from the report palette: blue left, red right, grey centre, green ZMP, purple COM.
const LEFT_COLOUR: RGBColor = PALETTE[0];
const RIGHT_COLOUR: RGBColor = PALETTE[3];
const CENTRE_COLOUR: RGBColor = GREY;
const ZMP_COLOUR: RGBColor = PALETTE[2];
const COM_COLOUR: RGBColor = PALETTE[4];

/// One drawn instant of the motion.
#[derive(Clone, Debug, PartialEq)]
pub struct AnimationFrame {
    /// Gait time, s.
    pub t_s: f64,
    /// Pose of the root link in the world.
    pub base: Placement,
    /// Joint positions, rad, URDF order (missing ones are 0, extra ones ignored).
    pub q: Vec<f64>,
    /// ZMP on the floor, m.
    pub zmp: [f64; 2],
    /// Centre of mass, m.
    pub com: [f64; 3],
    /// The support phase, as shown.
    pub phase: String,
}

/// What the animation shows besides the frames.
#[derive(Clone, Debug, PartialEq)]
pub struct AnimationOptions {
    /// The first line of text.
    pub title: String,
    /// Frames per second the frames were sampled at.
    pub fps: f64,
}

/// The label of a support phase.
pub fn phase_label(p: Phase) -> &'static str {
    match p {
        Phase::LeftStance => "single support on the left foot",
        Phase::RightStance => "single support on the right foot",
        Phase::DoubleStance => "double support",
    }
}

/// The records of a motion sampled every `1 / fps` s (from the first record; the records are
/// taken to be evenly spaced), the last frame at or before the last record: `floor(span * fps) + 1`
/// frames. A non-positive or non-finite `fps` means [`DEFAULT_FPS`].
pub fn frames_from_records(records: &[SampleRecord], fps: f64) -> Vec<AnimationFrame> {
    let fps = valid_fps(fps);
    let (Some(first), Some(last)) = (records.first(), records.last()) else {
        return Vec::new();
    };
    let span = last.sample.t - first.sample.t;
    if records.len() < 2 || !span.is_finite() || span <= 0.0 {
        return vec![frame_of(first)];
    }
    let dt = span / (records.len() - 1) as f64;
    let n = (span * fps + 1e-6).floor() as usize + 1;
    (0..n)
        .map(|k| {
            let i = (k as f64 / fps / dt).round() as usize;
            frame_of(&records[i.min(records.len() - 1)])
        })
        .collect()
}

fn valid_fps(fps: f64) -> f64 {
    if fps.is_finite() && fps > 0.0 {
        fps
    } else {
        DEFAULT_FPS
    }
}

fn frame_of(r: &SampleRecord) -> AnimationFrame {
    AnimationFrame {
        t_s: r.sample.t,
        base: r.sample.base.pose,
        q: r.sample.q.clone(),
        zmp: [r.zmp.x, r.zmp.y],
        com: [r.com.x, r.com.y, r.com.z],
        phase: phase_label(r.sample.phase).to_string(),
    }
}

/// The animation of a walk recorded from `plan` (e.g. `re-gait export`'s `walk.csv` records) at
/// [`DEFAULT_FPS`], titled with the gait's step parameters.
pub fn walk_svg(plan: &GaitPlan, records: &[SampleRecord]) -> String {
    let spec = plan.spec();
    let robot = &plan.context().robot;
    let opts = AnimationOptions {
        title: format!(
            "{}: walk of {} m steps, {} m high, {} s each",
            robot.name(),
            fmt_sig(spec.step_length_m, 3),
            fmt_sig(spec.step_height_m, 3),
            fmt_sig(spec.step_period_s, 3)
        ),
        fps: DEFAULT_FPS,
    };
    let feet = Some(&plan.context().feet);
    animation_svg(
        robot,
        feet,
        &frames_from_records(records, DEFAULT_FPS),
        &opts,
    )
}

// ---------------------------------------------------------------------------------------------
// Layout

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum View {
    Side,
    Front,
}

impl View {
    fn id(self) -> &'static str {
        match self {
            View::Side => "side",
            View::Front => "front",
        }
    }

    /// The world coordinate that runs across the panel.
    fn across(self, p: &Point3<f64>) -> f64 {
        match self {
            View::Side => p.x,
            View::Front => p.y,
        }
    }
}

/// One panel: where the world maps to on the page.
#[derive(Clone, Copy, Debug)]
struct Panel {
    view: View,
    /// px per m, both axes.
    scale: f64,
    left: f64,
    top: f64,
    width: f64,
    height: f64,
    /// World coordinate (across) at the left edge, m.
    lo_m: f64,
    /// Page y of the floor (z = 0).
    floor: f64,
}

impl Panel {
    fn px(&self, p: &Point3<f64>) -> (f64, f64) {
        (
            self.left + self.scale * (self.view.across(p) - self.lo_m),
            self.floor - self.scale * p.z,
        )
    }

    fn floor_px(&self, across_m: f64) -> f64 {
        self.left + self.scale * (across_m - self.lo_m)
    }
}

/// The page: both panels and the canvas size.
struct Layout {
    panels: [Panel; 2],
    width: f64,
    height: f64,
}

fn bounds(values: impl Iterator<Item = f64>) -> (f64, f64) {
    finite_bounds(values).unwrap_or((-0.1, 0.1))
}

fn layout(frames: &[WorldFrame]) -> Layout {
    let points = || {
        frames.iter().flat_map(|f| {
            f.strokes
                .iter()
                .flatten()
                .chain(f.soles.iter().flatten().flatten())
                .copied()
        })
    };
    let (x0, x1) = bounds(points().map(|p| p.x));
    let (y0, y1) = bounds(points().map(|p| p.y));
    let (_, z1) = bounds(points().map(|p| p.z));
    let (z0, z1) = (-PAD_M, z1.max(0.1) + PAD_M);
    let (x0, x1, y0, y1) = (x0 - PAD_M, x1 + PAD_M, y0 - PAD_M, y1 + PAD_M);
    let scale = (PLOT_H / (z1 - z0))
        .min(PLOT_W / ((x1 - x0) + (y1 - y0)))
        .floor()
        .max(1.0);
    let height = scale * (z1 - z0);
    let panel = |view, left, lo_m: f64, hi_m: f64| Panel {
        view,
        scale,
        left,
        top: TOP,
        width: scale * (hi_m - lo_m),
        height,
        lo_m,
        floor: TOP + scale * z1,
    };
    let side = panel(View::Side, MARGIN, x0, x1);
    let front = panel(View::Front, MARGIN + side.width + GAP, y0, y1);
    Layout {
        panels: [side, front],
        width: (front.left + front.width + MARGIN).max(640.0).ceil(),
        height: (TOP + height + BOTTOM).ceil(),
    }
}

// ---------------------------------------------------------------------------------------------
// Writing

fn points_attr(pts: impl Iterator<Item = (f64, f64)>) -> String {
    let v: Vec<String> = pts.map(|(x, y)| format!("{},{}", px(x), px(y))).collect();
    v.join(" ")
}

/// The document's timing: one `dur` for every animation.
struct Clock {
    frames: usize,
    dur: String,
}

impl Clock {
    /// `<animate>` of `attr` through `values` (one per frame), linear; nothing for one frame.
    fn animate(&self, attr: &str, values: &[String]) -> String {
        if self.frames < 2 {
            return String::new();
        }
        format!(
            "<animate attributeName=\"{attr}\" dur=\"{}s\" repeatCount=\"indefinite\" values=\"{}\"/>",
            self.dur,
            values.join(";")
        )
    }

    /// A discrete `visibility` animation: visible over the frames where `on[k]`, changes only.
    fn visibility(&self, on: &[bool]) -> String {
        if self.frames < 2 {
            return String::new();
        }
        let mut values = Vec::new();
        let mut times = Vec::new();
        for (k, &v) in on.iter().enumerate() {
            if k == 0 || v != on[k - 1] {
                values.push(if v { "visible" } else { "hidden" });
                times.push(fmt_sig(k as f64 / (self.frames - 1) as f64, 7));
            }
        }
        format!(
            "<animate attributeName=\"visibility\" dur=\"{}s\" repeatCount=\"indefinite\" \
             calcMode=\"discrete\" values=\"{}\" keyTimes=\"{}\"/>",
            self.dur,
            values.join(";"),
            times.join(";")
        )
    }
}

/// The animation of `frames` (sampled at `opts.fps`) for `robot` standing on `feet` (their soles
/// drawn; `None`: none): see the module documentation. No frames give a valid document with a
/// note; one frame a still picture.
pub fn animation_svg(
    robot: &Robot,
    feet: Option<&Feet>,
    frames: &[AnimationFrame],
    opts: &AnimationOptions,
) -> String {
    let fps = valid_fps(opts.fps);
    let (figure, soles, world) = world_frames(robot, feet, frames);
    let lay = layout(&world);
    let n = frames.len();
    let duration = n.saturating_sub(1) as f64 / fps;
    let clock = Clock {
        frames: n,
        dur: fmt_sig(duration, 9),
    };
    let mut s = String::new();
    let _ = writeln!(
        s,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" version=\"1.1\" width=\"{w}\" height=\"{h}\" \
         viewBox=\"0 0 {w} {h}\" font-family=\"DejaVu Sans, Helvetica, Arial, sans-serif\" \
         font-size=\"12\" data-frames=\"{n}\" data-fps=\"{}\" data-duration-s=\"{}\" data-t0-s=\"{}\">",
        fmt_sig(fps, 9),
        clock.dur,
        fmt_sig(frames.first().map_or(0.0, |f| f.t_s), 9),
        w = px(lay.width),
        h = px(lay.height),
    );
    defs(&mut s, &lay);
    let _ = writeln!(
        s,
        "<rect width=\"{}\" height=\"{}\" fill=\"#ffffff\"/>\n<text x=\"{MARGIN}\" y=\"22\" \
         font-size=\"15\" font-weight=\"bold\">{}</text>",
        px(lay.width),
        px(lay.height),
        escape(&opts.title)
    );
    let _ = writeln!(
        s,
        "<text x=\"{MARGIN}\" y=\"40\" font-size=\"10\" fill=\"#444444\">Both views at {} px per m, \
         z up. {n} frames at {} fps, looping every {} s.</text>",
        fmt_sig(lay.panels[0].scale, 6),
        fmt_sig(fps, 4),
        fmt_sig(duration, 4)
    );
    if frames.is_empty() {
        s.push_str("<text x=\"20\" y=\"100\">no data</text>\n</svg>\n");
        return s;
    }
    labels(&mut s, frames, &clock);
    for panel in &lay.panels {
        draw_panel(&mut s, panel, &figure, &soles, &world, &clock);
    }
    legend(&mut s, &lay);
    s.push_str("</svg>\n");
    s
}

fn defs(s: &mut String, lay: &Layout) {
    s.push_str("<defs>\n");
    for p in &lay.panels {
        let _ = writeln!(
            s,
            "<clipPath id=\"clip-{}\"><rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\"/></clipPath>",
            p.view.id(),
            px(p.left),
            px(p.top),
            px(p.width),
            px(p.height)
        );
    }
    for limb in [Limb::Left, Limb::Centre, Limb::Right] {
        let _ = writeln!(
            s,
            "<marker id=\"joint-{}\" viewBox=\"-3 -3 6 6\" markerUnits=\"userSpaceOnUse\" \
             markerWidth=\"6\" markerHeight=\"6\" refX=\"0\" refY=\"0\"><circle r=\"2\" \
             fill=\"#ffffff\" stroke=\"{}\" stroke-width=\"1.2\"/></marker>",
            limb.name(),
            limb.colour()
        );
    }
    s.push_str("</defs>\n");
}

/// The time label of every frame and one label per phase, each visible over its frames.
fn labels(s: &mut String, frames: &[AnimationFrame], clock: &Clock) {
    let n = frames.len();
    let _ = writeln!(
        s,
        "<g id=\"time-labels\" transform=\"translate({MARGIN},62)\" font-size=\"13\">"
    );
    for (k, f) in frames.iter().enumerate() {
        let on: Vec<bool> = (0..n).map(|i| i == k).collect();
        let _ = writeln!(
            s,
            "<text data-frame=\"{k}\" visibility=\"{}\">t = {:.2} s{}</text>",
            if k == 0 { "visible" } else { "hidden" },
            f.t_s,
            clock.visibility(&on)
        );
    }
    s.push_str("</g>\n");
    let mut phases: Vec<&str> = Vec::new();
    for f in frames {
        if !phases.contains(&f.phase.as_str()) {
            phases.push(&f.phase);
        }
    }
    let _ = writeln!(
        s,
        "<g id=\"phase-labels\" transform=\"translate({},62)\" font-size=\"13\">",
        MARGIN + 110.0
    );
    for p in phases {
        let on: Vec<bool> = frames.iter().map(|f| f.phase == p).collect();
        let _ = writeln!(
            s,
            "<text data-phase=\"{}\" visibility=\"{}\">{}{}</text>",
            escape(p),
            if on[0] { "visible" } else { "hidden" },
            escape(p),
            clock.visibility(&on)
        );
    }
    s.push_str("</g>\n");
}

/// An animated polyline or polygon through `pts[frame]`.
fn animated_shape(s: &mut String, tag: &str, attrs: &str, pts: &[Vec<(f64, f64)>], clock: &Clock) {
    let values: Vec<String> = pts.iter().map(|p| points_attr(p.iter().copied())).collect();
    let first = values.first().cloned().unwrap_or_default();
    let _ = writeln!(
        s,
        "<{tag} {attrs} points=\"{first}\">{}</{tag}>",
        clock.animate("points", &values)
    );
}

fn draw_panel(
    s: &mut String,
    p: &Panel,
    figure: &[Stroke],
    soles: &[Sole],
    world: &[WorldFrame],
    clock: &Clock,
) {
    let id = p.view.id();
    let (ox, oy) = (p.floor_px(0.0), p.floor);
    let _ = writeln!(
        s,
        "<g id=\"{id}\" data-view=\"{id}\" data-px-per-m=\"{}\" data-origin-px=\"{},{}\" \
         clip-path=\"url(#clip-{id})\">",
        fmt_sig(p.scale, 9),
        px(ox),
        px(oy)
    );
    floor(s, p);
    let pv = p.view as usize;
    for (i, sole) in soles.iter().enumerate() {
        let pts: Vec<Vec<(f64, f64)>> = world
            .iter()
            .map(|w| w.soles[i][pv].iter().map(|c| p.px(c)).collect())
            .collect();
        let attrs = format!(
            "id=\"{id}-sole-{}\" fill=\"{}\" fill-opacity=\"0.25\" stroke=\"{}\" stroke-width=\"1.2\"",
            sole.limb.name(),
            sole.limb.colour(),
            sole.limb.colour()
        );
        animated_shape(s, "polygon", &attrs, &pts, clock);
    }
    // The left side first: in the side view, seen from the right, it is the far side.
    for limb in [Limb::Left, Limb::Centre, Limb::Right] {
        for (i, st) in figure.iter().enumerate().filter(|(_, st)| st.limb == limb) {
            let pts: Vec<Vec<(f64, f64)>> = world
                .iter()
                .map(|w| w.strokes[i].iter().map(|c| p.px(c)).collect())
                .collect();
            let attrs = format!(
                "id=\"{id}-stroke-{i}\" data-limb=\"{}\" data-links=\"{}\" fill=\"none\" \
                 stroke=\"{}\" stroke-width=\"3\" stroke-linecap=\"round\" stroke-linejoin=\"round\" \
                 marker-start=\"url(#joint-{l})\" marker-mid=\"url(#joint-{l})\" marker-end=\"url(#joint-{l})\"",
                limb.name(),
                escape(&st.links),
                limb.colour(),
                l = limb.name()
            );
            animated_shape(s, "polyline", &attrs, &pts, clock);
        }
    }
    balance(s, p, world, clock);
    s.push_str("</g>\n");
    let _ = writeln!(
        s,
        "<text x=\"{}\" y=\"{}\" font-size=\"11\" fill=\"#333333\">{}</text>",
        px(p.left + 6.0),
        px(p.top + 14.0),
        match p.view {
            View::Side => "side view (x-z) from the right, x forward",
            View::Front => "front view (y-z) from ahead",
        }
    );
}

/// The panel frame, the floor with 0.1 m ticks (labelled in the side view), the ground below.
fn floor(s: &mut String, p: &Panel) {
    let right = p.left + p.width;
    let _ = writeln!(
        s,
        "<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"#f7f7f7\" stroke=\"#cccccc\"/>\n\
         <rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"#e4e0d8\"/>\n\
         <line x1=\"{}\" y1=\"{f}\" x2=\"{}\" y2=\"{f}\" stroke=\"#555555\" stroke-width=\"1.2\"/>",
        px(p.left),
        px(p.top),
        px(p.width),
        px(p.height),
        px(p.left),
        px(p.floor),
        px(p.width),
        px(p.top + p.height - p.floor),
        px(p.left),
        px(right),
        f = px(p.floor),
    );
    let hi = p.lo_m + p.width / p.scale;
    let first = (p.lo_m / 0.1).ceil() as i64;
    let last = (hi / 0.1).floor() as i64;
    for k in first..=last {
        let x = p.floor_px(k as f64 * 0.1);
        let _ = write!(
            s,
            "<line x1=\"{x}\" y1=\"{}\" x2=\"{x}\" y2=\"{}\" stroke=\"#888888\"/>",
            px(p.floor),
            px(p.floor + 5.0),
            x = px(x)
        );
        if p.view == View::Side && x >= p.left + 8.0 && x <= right - 8.0 {
            let _ = write!(
                s,
                "<text x=\"{}\" y=\"{}\" font-size=\"9\" fill=\"#666666\" text-anchor=\"middle\">{}</text>",
                px(x),
                px(p.floor + 15.0),
                fmt_sig(k as f64 * 0.1, 3)
            );
        }
    }
    s.push('\n');
}

/// The centre of mass (with a dashed drop line to its ground projection) and the ZMP.
fn balance(s: &mut String, p: &Panel, world: &[WorldFrame], clock: &Clock) {
    let (com_colour, zmp_colour) = (hex(COM_COLOUR), hex(ZMP_COLOUR));
    let id = p.view.id();
    let ground = |across: f64| (p.floor_px(across), p.floor);
    let com: Vec<(f64, f64)> = world.iter().map(|w| p.px(&w.com)).collect();
    let drop: Vec<Vec<(f64, f64)>> = world
        .iter()
        .zip(&com)
        .map(|(w, &c)| vec![c, ground(p.view.across(&w.com))])
        .collect();
    animated_shape(
        s,
        "polyline",
        &format!(
            "id=\"{id}-com-drop\" fill=\"none\" stroke=\"{com_colour}\" stroke-dasharray=\"3 2\""
        ),
        &drop,
        clock,
    );
    let circle = |s: &mut String, what: &str, pts: &[(f64, f64)], style: &str| {
        let cx: Vec<String> = pts.iter().map(|c| px(c.0)).collect();
        let cy: Vec<String> = pts.iter().map(|c| px(c.1)).collect();
        let _ = writeln!(
            s,
            "<circle id=\"{id}-{what}\" cx=\"{}\" cy=\"{}\" {style}>{}{}</circle>",
            cx.first().cloned().unwrap_or_default(),
            cy.first().cloned().unwrap_or_default(),
            clock.animate("cx", &cx),
            clock.animate("cy", &cy)
        );
    };
    let com_ground: Vec<(f64, f64)> = world
        .iter()
        .map(|w| ground(p.view.across(&w.com)))
        .collect();
    let zmp: Vec<(f64, f64)> = world
        .iter()
        .map(|w| {
            ground(if p.view == View::Side {
                w.zmp[0]
            } else {
                w.zmp[1]
            })
        })
        .collect();
    circle(
        s,
        "com",
        &com,
        &format!("r=\"5\" fill=\"#ffffff\" stroke=\"{com_colour}\" stroke-width=\"2\""),
    );
    circle(
        s,
        "com-ground",
        &com_ground,
        &format!("r=\"4.5\" fill=\"none\" stroke=\"{com_colour}\" stroke-width=\"1.5\""),
    );
    circle(s, "zmp", &zmp, &format!("r=\"3.5\" fill=\"{zmp_colour}\""));
}

/// The legend row and the scale bar below the panels.
fn legend(s: &mut String, lay: &Layout) {
    let (com, zmp_colour) = (hex(COM_COLOUR), hex(ZMP_COLOUR));
    let side = &lay.panels[0];
    let mut y = side.top + side.height + 20.0;
    let mut x = MARGIN;
    let mut entry = |s: &mut String, swatch: String, label: &str| {
        let w = 40.0 + text_width(label, 11.0);
        if x + w > lay.width - MARGIN && x > MARGIN {
            (x, y) = (MARGIN, y + 20.0);
        }
        let _ = writeln!(
            s,
            "<g transform=\"translate({},{})\">{swatch}<text x=\"20\" y=\"4\" font-size=\"11\">{}</text></g>",
            px(x),
            px(y),
            escape(label)
        );
        x += w;
    };
    for (limb, label) in [
        (Limb::Left, "left limbs"),
        (Limb::Right, "right limbs"),
        (Limb::Centre, "trunk and head"),
    ] {
        entry(
            s,
            format!(
                "<line x1=\"0\" y1=\"0\" x2=\"14\" y2=\"0\" stroke=\"{}\" stroke-width=\"3\"/>",
                limb.colour()
            ),
            label,
        );
    }
    entry(
        s,
        format!("<circle cx=\"7\" cy=\"0\" r=\"3.5\" fill=\"{zmp_colour}\"/>"),
        "ZMP",
    );
    entry(
        s,
        format!(
            "<circle cx=\"7\" cy=\"0\" r=\"5\" fill=\"#ffffff\" stroke=\"{com}\" stroke-width=\"2\"/>"
        ),
        "centre of mass",
    );
    entry(
        s,
        format!(
            "<circle cx=\"7\" cy=\"0\" r=\"4.5\" fill=\"none\" stroke=\"{com}\" stroke-width=\"1.5\"/>"
        ),
        "its ground projection",
    );
    let len = SCALE_BAR_M * side.scale;
    // After the legend on its last row if it fits, else on a row of its own.
    let (x0, y0) = if x + len + 50.0 <= lay.width - MARGIN {
        (x + 4.0, y)
    } else {
        (MARGIN, y + 20.0)
    };
    let _ = writeln!(
        s,
        "<g id=\"scale-bar\" data-length-m=\"{}\" data-length-px=\"{}\" stroke=\"#000000\" stroke-width=\"1.5\">\
         <line x1=\"{a}\" y1=\"{y}\" x2=\"{b}\" y2=\"{y}\"/><line x1=\"{a}\" y1=\"{t}\" x2=\"{a}\" y2=\"{u}\"/>\
         <line x1=\"{b}\" y1=\"{t}\" x2=\"{b}\" y2=\"{u}\"/>\
         <text x=\"{c}\" y=\"{v}\" font-size=\"11\" stroke=\"none\">{} m</text></g>",
        fmt_sig(SCALE_BAR_M, 3),
        px(len),
        fmt_sig(SCALE_BAR_M, 3),
        a = px(x0),
        b = px(x0 + len),
        y = px(y0),
        t = px(y0 - 4.0),
        u = px(y0 + 4.0),
        c = px(x0 + len + 8.0),
        v = px(y0 + 4.0),
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    fn robot(file: &str) -> Robot {
        Robot::from_urdf_file(format!("{}/urdf/{file}", env!("CARGO_MANIFEST_DIR"))).unwrap()
    }

    fn feet(r: &Robot) -> Option<Feet> {
        Feet::find(r, &crate::model::RobotRoles::conventional(r)).ok()
    }

    fn frame(robot: &Robot, t: f64) -> AnimationFrame {
        let mut base = Placement::identity();
        base.pos.z = 0.4;
        AnimationFrame {
            t_s: t,
            base,
            q: vec![0.0; robot.dof()],
            zmp: [0.0, 0.0],
            com: [0.0, 0.0, 0.3],
            phase: "double support".into(),
        }
    }

    #[test]
    fn one_value_per_frame_and_a_shared_duration() {
        let r = robot("re_sagittal7.urdf");
        let frames: Vec<AnimationFrame> = (0..11).map(|k| frame(&r, k as f64 * 0.04)).collect();
        let opts = AnimationOptions {
            title: "a < b".into(),
            fps: 25.0,
        };
        let svg = animation_svg(&r, feet(&r).as_ref(), &frames, &opts);
        assert!(svg.contains("data-frames=\"11\""));
        assert!(svg.contains("a &lt; b"));
        let durs: Vec<&str> = svg
            .split("dur=\"")
            .skip(1)
            .map(|rest| rest.split('"').next().unwrap())
            .collect();
        assert!(durs.len() > 10);
        assert!(durs.iter().all(|d| *d == "0.4s"), "{:?}", &durs[..3]);
        for anim in svg.split("<animate attributeName=\"points\"").skip(1) {
            let values = anim
                .split("values=\"")
                .nth(1)
                .unwrap()
                .split('"')
                .next()
                .unwrap();
            assert_eq!(values.split(';').count(), 11);
        }
    }

    #[test]
    fn no_frames_and_one_frame_are_valid_documents() {
        let r = robot("robo_erectus.urdf");
        let opts = AnimationOptions {
            title: "t".into(),
            fps: 0.0,
        };
        let empty = animation_svg(&r, feet(&r).as_ref(), &[], &opts);
        assert!(empty.contains("no data") && empty.trim_end().ends_with("</svg>"));
        let one = animation_svg(&r, feet(&r).as_ref(), &[frame(&r, 0.0)], &opts);
        assert!(!one.contains("<animate"));
        assert!(one.contains("id=\"side-sole-left\""));
    }
}
