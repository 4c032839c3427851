//! The drawing engine behind the report figures: number formatting, text escaping, 1-2-5 ticks,
//! axes and the mapping from data to pixels, the chart layout (title, axis labels, legend outside
//! the plot on the right, caption) and the SVG 1.1 document itself.
//!
//! Everything is a pure function of its inputs and writes plain text; nothing here knows about
//! gaits. Non-finite values never reach the output: point mappers drop them and number formatters
//! are only called on finite values.

use std::fmt::Write;

/// Width of every figure, in pixels (also the `viewBox` width).
pub const WIDTH: f64 = 720.0;
/// Height of every figure, in pixels (also the `viewBox` height).
pub const HEIGHT: f64 = 480.0;

/// Mean advance of one character of the sans-serif font, in ems; used to size margins and legends.
const CHAR_EM: f64 = 0.58;
const FONT_TITLE: f64 = 15.0;
const FONT_LABEL: f64 = 12.0;
const FONT_TICK: f64 = 11.0;
const FONT_LEGEND: f64 = 11.0;
const FONT_CAPTION: f64 = 10.0;
const LEGEND_ROW: f64 = 16.0;
const LEGEND_SWATCH: f64 = 22.0;
/// Longest legend label, in characters; longer labels are cut with an ellipsis.
const LEGEND_MAX_CHARS: usize = 30;
/// Pixel coordinates are clamped to this magnitude so a wild value cannot blow up the file.
const PX_LIMIT: f64 = 1.0e5;
/// Id of the clip path around the plot area.
const CLIP_ID: &str = "plot-area";
/// How far the clip path reaches past the plot frame, in pixels.
const CLIP_MARGIN: f64 = 2.0;

/// Ten distinguishable line colours (the Tableau 10 palette).
pub const PALETTE: [&str; 10] = [
    "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
    "#bcbd22", "#17becf",
];

/// Dash patterns used once the palette has been cycled through, so series 0 and 10 still differ.
const CYCLE_DASHES: [Option<&str>; 3] = [None, Some("7 3"), Some("2 2")];

// ---------------------------------------------------------------------------------------------
// Text and numbers
// ---------------------------------------------------------------------------------------------

/// `s` made safe for XML text and attribute values: `&`, `<`, `>`, `"` and `'` become entities and
/// characters XML 1.0 forbids (control characters other than tab, newline and carriage return) are
/// dropped.
pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            '\t' | '\n' | '\r' => out.push(c),
            c if (c as u32) < 0x20 || c == '\u{FFFE}' || c == '\u{FFFF}' => {}
            c => out.push(c),
        }
    }
    out
}

/// Drops trailing zeros after a decimal point, and the point itself if nothing follows it.
fn trim_zeros(s: &str) -> &str {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.')
    } else {
        s
    }
}

/// `v` with at most `sig` significant digits, trailing zeros dropped: `1234.5678 -> "1235"`,
/// `123456 -> "123500"`, `0.000123456 -> "0.0001235"`, `-2.5 -> "-2.5"`; scientific (`"1.5e-5"`, `"2e6"`) below 1e-4 and
/// from 1e6 on. Non-finite input gives an empty string, so it can never print as `NaN` or `inf`.
pub fn fmt_sig(v: f64, sig: usize) -> String {
    if !v.is_finite() {
        return String::new();
    }
    if v == 0.0 {
        return "0".to_string();
    }
    let sig = sig.clamp(1, 17);
    // Round to `sig` digits first, so 9999.7 at 4 digits takes the exponent of 1.000e4.
    let sci = format!("{:.*e}", sig - 1, v);
    let (mantissa, exp) = sci.split_once('e').unwrap_or((sci.as_str(), "0"));
    let exp: i32 = exp.parse().unwrap_or(0);
    if !(-4..6).contains(&exp) {
        format!("{}e{}", trim_zeros(mantissa), exp)
    } else {
        let decimals = sig as i32 - 1 - exp;
        if decimals >= 0 {
            trim_zeros(&format!("{v:.*}", decimals as usize)).to_string()
        } else {
            // More integer digits than `sig`: round away the excess ones (123456 -> 123500).
            let q = 10f64.powi(-decimals);
            format!("{:.0}", (v / q).round() * q)
        }
    }
}

/// A pixel coordinate: two decimals at most, trailing zeros dropped, never `-0`.
pub fn fmt_px(v: f64) -> String {
    let v = if v.is_finite() {
        v.clamp(-PX_LIMIT, PX_LIMIT)
    } else {
        0.0
    };
    let s = format!("{v:.2}");
    let t = trim_zeros(&s);
    if t == "-0" {
        "0".to_string()
    } else {
        t.to_string()
    }
}

/// Estimated rendered width of `s` at font size `size`, in pixels.
pub fn text_width(s: &str, size: f64) -> f64 {
    s.chars().count() as f64 * size * CHAR_EM
}

/// `s` cut to at most `max` characters, ending in an ellipsis when cut.
fn truncate(s: &str, max: usize) -> String {
    if s.chars().count() <= max {
        s.to_string()
    } else {
        let mut t: String = s.chars().take(max.saturating_sub(1)).collect();
        t.push('…');
        t
    }
}

/// Greedy word wrap of `s` into lines of at most `width` characters (a longer word gets its own
/// line).
fn wrap(s: &str, width: usize) -> Vec<String> {
    let mut lines = Vec::new();
    let mut line = String::new();
    for word in s.split_whitespace() {
        if !line.is_empty() && line.chars().count() + 1 + word.chars().count() > width {
            lines.push(std::mem::take(&mut line));
        }
        if !line.is_empty() {
            line.push(' ');
        }
        line.push_str(word);
    }
    if !line.is_empty() {
        lines.push(line);
    }
    lines
}

// ---------------------------------------------------------------------------------------------
// Ranges and ticks
// ---------------------------------------------------------------------------------------------

/// A tick step of the form {1, 2, 5} x 10^k that cuts `span` into about `target` intervals (the
/// mantissa is picked by geometric midpoints: below sqrt 2 -> 1, below sqrt 10 -> 2, below sqrt 50
/// -> 5, else 10). A zero or non-finite span gives 1.
pub fn nice_step(span: f64, target: usize) -> f64 {
    let span = span.abs();
    if !(span.is_finite() && span > 0.0) {
        return 1.0;
    }
    let raw = span / target.max(1) as f64;
    let exp = raw.log10().floor() as i32;
    let mag = 10f64.powi(exp);
    let m = raw / mag;
    let mantissa = if m < std::f64::consts::SQRT_2 {
        1.0
    } else if m < 10f64.sqrt() {
        2.0
    } else if m < 50f64.sqrt() {
        5.0
    } else {
        10.0
    };
    mantissa * mag
}

/// `k` rounded when it is within rounding noise of an integer, else `f(k)` (floor or ceil).
fn snap(k: f64, f: fn(f64) -> f64) -> f64 {
    if (k - k.round()).abs() < 1e-6 {
        k.round()
    } else {
        f(k)
    }
}

/// The multiples of `step` inside `[lo, hi]` (both ends included up to rounding noise). Values
/// within noise of zero are exactly zero. Empty for a bad step or more than 500 ticks.
pub fn ticks_in(lo: f64, hi: f64, step: f64) -> Vec<f64> {
    if !(step > 0.0 && step.is_finite() && lo.is_finite() && hi.is_finite() && lo <= hi) {
        return Vec::new();
    }
    let k0 = snap(lo / step, f64::ceil);
    let k1 = snap(hi / step, f64::floor);
    let span = k1 - k0;
    if span.is_nan() || span > 500.0 {
        return Vec::new();
    }
    let mut ticks = Vec::new();
    let mut k = k0;
    while k <= k1 {
        let v = k * step;
        ticks.push(if v.abs() < step * 1e-9 { 0.0 } else { v });
        k += 1.0;
    }
    ticks
}

/// Ticks for `[lo, hi]`: the multiples of [`nice_step`]`(hi - lo, target)` inside the range.
pub fn nice_ticks(lo: f64, hi: f64, target: usize) -> Vec<f64> {
    let (lo, hi) = pad_range(lo, hi);
    ticks_in(lo, hi, nice_step(hi - lo, target))
}

/// A usable, increasing range from two ends: swapped if reversed, `(0, 1)` if either end is not
/// finite, and padded around its centre when it has (almost) zero width — by 10 % of the value, or
/// by 1 around zero — so a constant series still gets an axis.
pub fn pad_range(lo: f64, hi: f64) -> (f64, f64) {
    if !(lo.is_finite() && hi.is_finite()) {
        return (0.0, 1.0);
    }
    let (lo, hi) = (lo.clamp(-1e300, 1e300), hi.clamp(-1e300, 1e300));
    let (lo, hi) = if lo <= hi { (lo, hi) } else { (hi, lo) };
    let scale = lo.abs().max(hi.abs());
    if hi - lo > scale * 1e-9 && hi - lo > 1e-300 {
        return (lo, hi);
    }
    let c = 0.5 * (lo + hi);
    let pad = if c != 0.0 { c.abs() * 0.1 } else { 1.0 };
    (c - pad, c + pad)
}

/// Min and max of the finite values, or `None` when there are none.
pub fn finite_bounds(values: impl IntoIterator<Item = f64>) -> Option<(f64, f64)> {
    values
        .into_iter()
        .filter(|v| v.is_finite())
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
        })
}

/// One axis: its data range, linear or logarithmic, and its ticks.
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    /// Data value at the low end (left or bottom).
    pub lo: f64,
    /// Data value at the high end (right or top).
    pub hi: f64,
    /// Logarithmic (base 10); `lo` and `hi` are then powers of ten.
    pub log: bool,
    /// Tick step: in data units, or in decades for a log axis.
    pub step: f64,
    /// Labelled ticks, in data units, increasing.
    pub ticks: Vec<f64>,
    /// Unlabelled minor ticks (log axes: 2..9 times each decade).
    pub minor: Vec<f64>,
}

/// How to choose an axis from the data.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AxisSpec {
    /// Data range widened to the enclosing multiples of a 1-2-5 step.
    Nice(f64, f64),
    /// Exactly this range, with 1-2-5 ticks inside it.
    Fixed(f64, f64),
    /// Logarithmic over the decades enclosing this (positive) range.
    Log(f64, f64),
}

impl AxisSpec {
    /// The axis for a plot side of `pixels` length, aiming at one tick every `spacing` pixels.
    pub fn build(self, pixels: f64, spacing: f64) -> Axis {
        let target = ((pixels / spacing).round() as usize).clamp(2, 12);
        match self {
            AxisSpec::Nice(lo, hi) => Axis::nice(lo, hi, target),
            AxisSpec::Fixed(lo, hi) => Axis::fixed(lo, hi, target),
            AxisSpec::Log(lo, hi) => Axis::log(lo, hi),
        }
    }
}

impl Axis {
    /// Linear, over `[lo, hi]` exactly, ticks every `step`.
    pub fn with_step(lo: f64, hi: f64, step: f64) -> Self {
        Axis {
            lo,
            hi,
            log: false,
            step,
            ticks: ticks_in(lo, hi, step),
            minor: Vec::new(),
        }
    }

    /// Linear, `[lo, hi]` (padded if degenerate) widened to multiples of a 1-2-5 step giving
    /// about `target` intervals.
    pub fn nice(lo: f64, hi: f64, target: usize) -> Self {
        let (lo, hi) = pad_range(lo, hi);
        let step = nice_step(hi - lo, target);
        let lo = snap(lo / step, f64::floor) * step;
        let hi = snap(hi / step, f64::ceil) * step;
        Self::with_step(lo, hi, step)
    }

    /// Linear over exactly `[lo, hi]` (padded if degenerate), 1-2-5 ticks inside.
    pub fn fixed(lo: f64, hi: f64, target: usize) -> Self {
        let (lo, hi) = pad_range(lo, hi);
        Self::with_step(lo, hi, nice_step(hi - lo, target))
    }

    /// Logarithmic over the decades enclosing `[lo, hi]`; a range that is not positive and finite
    /// falls back to 1..10. At most about eight labelled decades; minor ticks at 2..9 x 10^k when
    /// each decade is labelled and there are at most six.
    pub fn log(lo: f64, hi: f64) -> Self {
        let (lo, hi) = if lo.is_finite() && hi.is_finite() && lo > 0.0 && hi > 0.0 {
            (lo.min(hi), lo.max(hi))
        } else {
            (1.0, 10.0)
        };
        let e0 = snap(lo.log10(), f64::floor);
        let mut e1 = snap(hi.log10(), f64::ceil);
        if e1 <= e0 {
            e1 = e0 + 1.0;
        }
        let decades = e1 - e0;
        let step = (decades / 8.0).ceil().max(1.0);
        let e1 = e0 + (decades / step).ceil() * step;
        let mut ticks = Vec::new();
        let mut e = e0;
        while e <= e1 + 0.5 {
            ticks.push(10f64.powi(e as i32));
            e += step;
        }
        let mut minor = Vec::new();
        if step == 1.0 && decades <= 6.0 {
            let mut e = e0;
            while e < e1 {
                for m in 2..=9 {
                    minor.push(m as f64 * 10f64.powi(e as i32));
                }
                e += 1.0;
            }
        }
        Axis {
            lo: 10f64.powi(e0 as i32),
            hi: 10f64.powi(e1 as i32),
            log: true,
            step,
            ticks,
            minor,
        }
    }

    /// Where `v` falls along the axis: 0 at `lo`, 1 at `hi`; `None` for values the axis cannot
    /// show (not finite, or not positive on a log axis).
    pub fn frac(&self, v: f64) -> Option<f64> {
        if !v.is_finite() {
            return None;
        }
        let f = if self.log {
            if v <= 0.0 {
                return None;
            }
            let (a, b) = (self.lo.log10(), self.hi.log10());
            (v.log10() - a) / (b - a)
        } else {
            (v - self.lo) / (self.hi - self.lo)
        };
        f.is_finite().then_some(f)
    }

    /// The label of tick `v`: as many decimals as the step needs, switching to scientific form
    /// (with enough significant digits to tell neighbours apart) when the axis reaches 1e6 or
    /// stays below 1e-3.
    pub fn label(&self, v: f64) -> String {
        if self.log {
            return fmt_sig(v, 3);
        }
        if v == 0.0 {
            return "0".to_string();
        }
        let e = (self.step.log10() + 1e-9).floor() as i32;
        let big = self.lo.abs().max(self.hi.abs());
        if !(1e-3..1e6).contains(&big) {
            let sig = (big.log10().floor() as i32 - e + 1).clamp(1, 15) as usize;
            fmt_sig(v, sig)
        } else {
            let decimals = (-e).max(0) as usize;
            format!("{v:.decimals$}")
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Frame: the plot rectangle and the mapping from data to pixels
// ---------------------------------------------------------------------------------------------

/// An axis-aligned rectangle in pixels (y down).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rect {
    pub x: f64,
    pub y: f64,
    pub w: f64,
    pub h: f64,
}

impl Rect {
    pub fn right(&self) -> f64 {
        self.x + self.w
    }
    pub fn bottom(&self) -> f64 {
        self.y + self.h
    }
}

/// The plot area and its two axes: maps data to pixel coordinates.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    pub rect: Rect,
    pub x: Axis,
    pub y: Axis,
}

impl Frame {
    /// Pixel column of data `x` (unclamped), or `None` if the axis cannot show it.
    pub fn px(&self, x: f64) -> Option<f64> {
        self.x.frac(x).map(|f| self.rect.x + f * self.rect.w)
    }

    /// Pixel row of data `y` (unclamped; up in data is up on screen).
    pub fn py(&self, y: f64) -> Option<f64> {
        self.y
            .frac(y)
            .map(|f| self.rect.y + (1.0 - f) * self.rect.h)
    }

    /// Pixel position of a data point, `None` if either coordinate cannot be shown.
    pub fn map(&self, (x, y): (f64, f64)) -> Option<(f64, f64)> {
        Some((self.px(x)?, self.py(y)?))
    }

    /// The `points` attribute value for the drawable data points, and how many there were.
    pub fn points_attr(&self, points: impl IntoIterator<Item = (f64, f64)>) -> (String, usize) {
        let mut s = String::new();
        let mut n = 0;
        for (x, y) in points.into_iter().filter_map(|p| self.map(p)) {
            if n > 0 {
                s.push(' ');
            }
            let _ = write!(s, "{},{}", fmt_px(x), fmt_px(y));
            n += 1;
        }
        (s, n)
    }
}

// ---------------------------------------------------------------------------------------------
// Styles and shapes
// ---------------------------------------------------------------------------------------------

/// How a line or an area is stroked and filled.
#[derive(Clone, Debug, PartialEq)]
pub struct Style {
    pub colour: String,
    pub width: f64,
    /// SVG `stroke-dasharray`, e.g. `"6 4"`.
    pub dash: Option<String>,
    /// Fill colour and opacity, for areas.
    pub fill: Option<(String, f64)>,
}

impl Style {
    /// A solid line.
    pub fn line(colour: &str, width: f64) -> Self {
        Style {
            colour: colour.to_string(),
            width,
            dash: None,
            fill: None,
        }
    }

    /// This style dashed.
    pub fn dashed(mut self, dash: &str) -> Self {
        self.dash = Some(dash.to_string());
        self
    }

    /// The default style of series `i`: palette colour, then dashed variants after ten.
    pub fn series(i: usize) -> Self {
        let mut s = Style::line(PALETTE[i % PALETTE.len()], 1.6);
        if let Some(d) = CYCLE_DASHES[(i / PALETTE.len()) % CYCLE_DASHES.len()] {
            s = s.dashed(d);
        }
        s
    }

    fn stroke_attrs(&self) -> String {
        let mut s = format!(
            "stroke=\"{}\" stroke-width=\"{}\"",
            escape(&self.colour),
            fmt_sig(self.width, 3)
        );
        if let Some(d) = &self.dash {
            let _ = write!(s, " stroke-dasharray=\"{}\"", escape(d));
        }
        s
    }

    fn fill_attrs(&self) -> String {
        match &self.fill {
            Some((c, o)) => {
                format!(
                    "fill=\"{}\" fill-opacity=\"{}\"",
                    escape(c),
                    fmt_sig(o.clamp(0.0, 1.0), 3)
                )
            }
            None => "fill=\"none\"".to_string(),
        }
    }
}

/// Appends one `<polyline>` through the drawable `points` (non-finite ones are skipped), plus a
/// dot when only one point is left so it stays visible. Always writes the polyline, even empty, so
/// series and polylines correspond one to one. Returns the number of points drawn.
pub fn polyline(
    out: &mut String,
    frame: &Frame,
    points: impl IntoIterator<Item = (f64, f64)>,
    style: &Style,
) -> usize {
    let (attr, n) = frame.points_attr(points);
    let _ = writeln!(
        out,
        "<polyline points=\"{attr}\" fill=\"none\" {} stroke-linejoin=\"round\" \
         stroke-linecap=\"round\"/>",
        style.stroke_attrs()
    );
    if n == 1 {
        let (x, y) = attr.split_once(',').unwrap_or(("0", "0"));
        let _ = writeln!(
            out,
            "<circle cx=\"{x}\" cy=\"{y}\" r=\"{}\" fill=\"{}\"/>",
            fmt_sig(style.width + 1.5, 3),
            escape(&style.colour)
        );
    }
    n
}

/// Appends one closed `<polygon>` through the drawable `vertices`. Returns the vertex count.
pub fn polygon(
    out: &mut String,
    frame: &Frame,
    vertices: impl IntoIterator<Item = (f64, f64)>,
    style: &Style,
) -> usize {
    let (attr, n) = frame.points_attr(vertices);
    let _ = writeln!(
        out,
        "<polygon points=\"{attr}\" {} {} stroke-linejoin=\"round\"/>",
        style.fill_attrs(),
        style.stroke_attrs()
    );
    n
}

/// Appends a horizontal line across the plot at data `y`, if the axis can show it.
pub fn hline(out: &mut String, frame: &Frame, y: f64, style: &Style) {
    if let Some(py) = frame.py(y) {
        let py = fmt_px(py);
        let _ = writeln!(
            out,
            "<line x1=\"{}\" y1=\"{py}\" x2=\"{}\" y2=\"{py}\" {}/>",
            fmt_px(frame.rect.x),
            fmt_px(frame.rect.right()),
            style.stroke_attrs()
        );
    }
}

// ---------------------------------------------------------------------------------------------
// Chart: layout and document
// ---------------------------------------------------------------------------------------------

/// What a legend entry shows next to its label.
#[derive(Clone, Debug, PartialEq)]
pub enum Swatch {
    /// A short line in the style.
    Line(Style),
    /// A small filled box in the style.
    Area(Style),
}

/// One legend row.
#[derive(Clone, Debug, PartialEq)]
pub struct LegendEntry {
    pub label: String,
    pub swatch: Swatch,
}

/// The text around a plot: title, axis labels, legend, caption.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Chart {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    /// Wrapped to the figure width under the x label; empty for none.
    pub caption: String,
    pub legend: Vec<LegendEntry>,
}

impl Chart {
    fn legend_labels(&self) -> impl Iterator<Item = String> + '_ {
        self.legend
            .iter()
            .map(|e| truncate(&e.label, LEGEND_MAX_CHARS))
    }

    /// Width the legend column needs, 0 without a legend.
    fn legend_width(&self) -> f64 {
        self.legend_labels()
            .map(|l| text_width(&l, FONT_LEGEND))
            .fold(None, |m: Option<f64>, w| Some(m.map_or(w, |m| m.max(w))))
            .map_or(0.0, |w| LEGEND_SWATCH + 6.0 + w)
    }

    fn caption_lines(&self) -> Vec<String> {
        let chars = ((WIDTH - 40.0) / (FONT_CAPTION * CHAR_EM)) as usize;
        wrap(&self.caption, chars)
    }

    /// The plot rectangle for a left margin of `left` pixels: the room the title, x axis,
    /// caption and legend leave.
    pub fn plot_rect(&self, left: f64) -> Rect {
        let top = if self.title.trim().is_empty() {
            16.0
        } else {
            42.0
        };
        let bottom = 48.0 + 13.0 * self.caption_lines().len() as f64;
        let legend = self.legend_width();
        let right = if legend > 0.0 { legend + 28.0 } else { 20.0 };
        Rect {
            x: left,
            y: top,
            w: (WIDTH - left - right).max(40.0),
            h: (HEIGHT - top - bottom).max(40.0),
        }
    }

    /// The left margin the tick labels of `y` need beside the rotated y label.
    pub fn left_margin(y: &Axis) -> f64 {
        let widest = y
            .ticks
            .iter()
            .map(|&t| text_width(&y.label(t), FONT_TICK))
            .fold(0.0, f64::max);
        (widest + 36.0).max(52.0)
    }

    /// The frame for this chart with axes chosen by `x` and `y` (about one x tick per 80 px and
    /// one y tick per 45 px).
    pub fn frame(&self, x: AxisSpec, y: AxisSpec) -> Frame {
        let guess = self.plot_rect(60.0);
        let y_axis = y.build(guess.h, 45.0);
        let rect = self.plot_rect(Self::left_margin(&y_axis));
        let x_axis = x.build(rect.w, 80.0);
        Frame {
            rect,
            x: x_axis,
            y: y_axis,
        }
    }

    /// The whole SVG document: `body` (already-drawn data, clipped to the plot area) inside the
    /// axes, grid, labels and legend. Without data a "no data" note is written in the middle.
    pub fn render(&self, frame: &Frame, body: &str, has_data: bool) -> String {
        let mut s = String::with_capacity(body.len() + 8192);
        let r = frame.rect;
        let _ = writeln!(
            s,
            "<?xml version=\"1.0\" encoding=\"UTF-8\" standalone=\"no\"?>"
        );
        let _ = writeln!(
            s,
            "<svg xmlns=\"http://www.w3.org/2000/svg\" version=\"1.1\" width=\"{w}\" height=\"{h}\" \
             viewBox=\"0 0 {w} {h}\" font-family=\"DejaVu Sans, Helvetica, Arial, sans-serif\" \
             font-size=\"{}\">",
            fmt_sig(FONT_TICK, 3),
            w = fmt_px(WIDTH),
            h = fmt_px(HEIGHT)
        );
        let _ = writeln!(s, "<title>{}</title>", escape(&self.title));
        let _ = writeln!(
            s,
            "<rect x=\"0\" y=\"0\" width=\"{}\" height=\"{}\" fill=\"white\"/>",
            fmt_px(WIDTH),
            fmt_px(HEIGHT)
        );
        let rect_attrs = format!(
            "x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\"",
            fmt_px(r.x),
            fmt_px(r.y),
            fmt_px(r.w),
            fmt_px(r.h)
        );
        // The clip reaches a little past the frame so a line lying on the frame (a maximum that
        // is exactly the top tick) stays fully visible; it is drawn over the frame.
        let _ = writeln!(
            s,
            "<defs><clipPath id=\"{CLIP_ID}\"><rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\"/></clipPath></defs>",
            fmt_px(r.x - CLIP_MARGIN),
            fmt_px(r.y - CLIP_MARGIN),
            fmt_px(r.w + 2.0 * CLIP_MARGIN),
            fmt_px(r.h + 2.0 * CLIP_MARGIN)
        );
        self.grid(&mut s, frame);
        let _ = writeln!(
            s,
            "<rect {rect_attrs} fill=\"none\" stroke=\"#333333\" stroke-width=\"1\"/>"
        );
        let _ = writeln!(s, "<g clip-path=\"url(#{CLIP_ID})\">");
        s.push_str(body);
        let _ = writeln!(s, "</g>");
        self.ticks(&mut s, frame);
        self.labels(&mut s, frame);
        self.draw_legend(&mut s, frame);
        if !has_data {
            let _ = writeln!(
                s,
                "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\" font-size=\"14\" fill=\"#888888\">no data</text>",
                fmt_px(r.x + r.w / 2.0),
                fmt_px(r.y + r.h / 2.0)
            );
        }
        s.push_str("</svg>\n");
        s
    }

    fn grid(&self, s: &mut String, f: &Frame) {
        let r = f.rect;
        let _ = writeln!(s, "<g stroke=\"#e6e6e6\" stroke-width=\"1\">");
        for &t in &f.x.ticks {
            if let Some(x) = f.px(t) {
                let x = fmt_px(x);
                let _ = writeln!(
                    s,
                    "<line x1=\"{x}\" y1=\"{}\" x2=\"{x}\" y2=\"{}\"/>",
                    fmt_px(r.y),
                    fmt_px(r.bottom())
                );
            }
        }
        for &t in &f.y.ticks {
            if let Some(y) = f.py(t) {
                let y = fmt_px(y);
                let _ = writeln!(
                    s,
                    "<line x1=\"{}\" y1=\"{y}\" x2=\"{}\" y2=\"{y}\"/>",
                    fmt_px(r.x),
                    fmt_px(r.right())
                );
            }
        }
        let _ = writeln!(s, "</g>");
    }

    fn ticks(&self, s: &mut String, f: &Frame) {
        let r = f.rect;
        let _ = writeln!(s, "<g stroke=\"#333333\" stroke-width=\"1\">");
        for (ticks, len) in [(&f.x.ticks, 5.0), (&f.x.minor, 3.0)] {
            for &t in ticks {
                if let Some(x) = f
                    .px(t)
                    .filter(|x| (r.x - 0.5..=r.right() + 0.5).contains(x))
                {
                    let x = fmt_px(x);
                    let _ = writeln!(
                        s,
                        "<line x1=\"{x}\" y1=\"{}\" x2=\"{x}\" y2=\"{}\"/>",
                        fmt_px(r.bottom()),
                        fmt_px(r.bottom() + len)
                    );
                }
            }
        }
        for (ticks, len) in [(&f.y.ticks, 5.0), (&f.y.minor, 3.0)] {
            for &t in ticks {
                if let Some(y) = f
                    .py(t)
                    .filter(|y| (r.y - 0.5..=r.bottom() + 0.5).contains(y))
                {
                    let y = fmt_px(y);
                    let _ = writeln!(
                        s,
                        "<line x1=\"{}\" y1=\"{y}\" x2=\"{}\" y2=\"{y}\"/>",
                        fmt_px(r.x - len),
                        fmt_px(r.x)
                    );
                }
            }
        }
        let _ = writeln!(s, "</g>");

        // x labels: thin them out (every k-th tick) if neighbours would touch.
        let labels: Vec<(f64, String)> =
            f.x.ticks
                .iter()
                .filter_map(|&t| Some((f.px(t)?, f.x.label(t))))
                .collect();
        let widest = labels
            .iter()
            .map(|(_, l)| text_width(l, FONT_TICK))
            .fold(0.0, f64::max);
        let spacing = if labels.len() > 1 {
            (labels[1].0 - labels[0].0).abs()
        } else {
            f64::INFINITY
        };
        let every = if spacing > 0.0 {
            ((widest + 8.0) / spacing).ceil().max(1.0) as usize
        } else {
            1
        };
        let _ = writeln!(
            s,
            "<g fill=\"#222222\" font-size=\"{}\">",
            fmt_sig(FONT_TICK, 3)
        );
        for (x, l) in labels.iter().step_by(every) {
            let _ = writeln!(
                s,
                "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{}</text>",
                fmt_px(*x),
                fmt_px(r.bottom() + 17.0),
                escape(l)
            );
        }
        for &t in &f.y.ticks {
            if let Some(y) = f.py(t) {
                let _ = writeln!(
                    s,
                    "<text x=\"{}\" y=\"{}\" text-anchor=\"end\">{}</text>",
                    fmt_px(r.x - 7.0),
                    fmt_px(y + FONT_TICK * 0.35),
                    escape(&f.y.label(t))
                );
            }
        }
        let _ = writeln!(s, "</g>");
    }

    fn labels(&self, s: &mut String, f: &Frame) {
        let r = f.rect;
        if !self.title.trim().is_empty() {
            let fit = (WIDTH - 24.0) / (self.title.chars().count() as f64 * CHAR_EM);
            let size = FONT_TITLE.min(fit).max(8.0);
            let _ = writeln!(
                s,
                "<text x=\"{}\" y=\"26\" text-anchor=\"middle\" font-size=\"{}\" font-weight=\"bold\" fill=\"#111111\">{}</text>",
                fmt_px(WIDTH / 2.0),
                fmt_sig(size, 3),
                escape(&self.title)
            );
        }
        if !self.x_label.is_empty() {
            let _ = writeln!(
                s,
                "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\" font-size=\"{}\" fill=\"#111111\">{}</text>",
                fmt_px(r.x + r.w / 2.0),
                fmt_px(r.bottom() + 37.0),
                fmt_sig(FONT_LABEL, 3),
                escape(&self.x_label)
            );
        }
        if !self.y_label.is_empty() {
            let (x, y) = (fmt_px(17.0), fmt_px(r.y + r.h / 2.0));
            let _ = writeln!(
                s,
                "<text x=\"{x}\" y=\"{y}\" transform=\"rotate(-90 {x} {y})\" text-anchor=\"middle\" font-size=\"{}\" fill=\"#111111\">{}</text>",
                fmt_sig(FONT_LABEL, 3),
                escape(&self.y_label)
            );
        }
        for (i, line) in self.caption_lines().iter().enumerate() {
            let _ = writeln!(
                s,
                "<text x=\"20\" y=\"{}\" font-size=\"{}\" fill=\"#444444\">{}</text>",
                fmt_px(r.bottom() + 56.0 + 13.0 * i as f64),
                fmt_sig(FONT_CAPTION, 3),
                escape(line)
            );
        }
    }

    fn draw_legend(&self, s: &mut String, f: &Frame) {
        if self.legend.is_empty() {
            return;
        }
        let r = f.rect;
        let x0 = r.right() + 14.0;
        let rows = (((r.h - 4.0) / LEGEND_ROW).floor() as usize).max(1);
        let shown = if self.legend.len() > rows {
            rows - 1
        } else {
            self.legend.len()
        };
        let _ = writeln!(
            s,
            "<g font-size=\"{}\" fill=\"#222222\">",
            fmt_sig(FONT_LEGEND, 3)
        );
        for (i, (entry, label)) in self
            .legend
            .iter()
            .zip(self.legend_labels())
            .take(shown)
            .enumerate()
        {
            let y = r.y + 8.0 + LEGEND_ROW * i as f64;
            match &entry.swatch {
                Swatch::Line(st) => {
                    let _ = writeln!(
                        s,
                        "<line x1=\"{}\" y1=\"{y}\" x2=\"{}\" y2=\"{y}\" {}/>",
                        fmt_px(x0),
                        fmt_px(x0 + LEGEND_SWATCH),
                        st.stroke_attrs(),
                        y = fmt_px(y)
                    );
                }
                Swatch::Area(st) => {
                    let _ = writeln!(
                        s,
                        "<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"10\" {} {}/>",
                        fmt_px(x0),
                        fmt_px(y - 5.0),
                        fmt_px(LEGEND_SWATCH),
                        st.fill_attrs(),
                        st.stroke_attrs()
                    );
                }
            }
            let _ = writeln!(
                s,
                "<text x=\"{}\" y=\"{}\">{}</text>",
                fmt_px(x0 + LEGEND_SWATCH + 6.0),
                fmt_px(y + FONT_LEGEND * 0.35),
                escape(&label)
            );
        }
        if shown < self.legend.len() {
            let y = r.y + 8.0 + LEGEND_ROW * shown as f64;
            let _ = writeln!(
                s,
                "<text x=\"{}\" y=\"{}\" fill=\"#666666\">… and {} more</text>",
                fmt_px(x0),
                fmt_px(y + FONT_LEGEND * 0.35),
                self.legend.len() - shown
            );
        }
        let _ = writeln!(s, "</g>");
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::{
        ConvergencePoint, GaussianSnapshot, LinePlot, Polygon, Series, convergence_svg, line_plot,
        probability_model_svg, torques_svg, zmp_svg,
    };

    // -----------------------------------------------------------------------------------------
    // A minimal XML well-formedness checker: one root element, balanced and properly nested tags,
    // quoted attribute values without '<', no duplicate attributes, only known entities, no raw
    // '<' or stray text outside the root.
    // -----------------------------------------------------------------------------------------

    fn check_entities(t: &str) -> Result<(), String> {
        let mut rest = t;
        while let Some(i) = rest.find('&') {
            let after = &rest[i + 1..];
            let end = after
                .find(';')
                .ok_or_else(|| format!("unterminated entity in {t:?}"))?;
            let name = &after[..end];
            let ok = matches!(name, "amp" | "lt" | "gt" | "quot" | "apos")
                || (name.len() > 1
                    && name.starts_with('#')
                    && (name[1..].chars().all(|c| c.is_ascii_digit())
                        || (name.len() > 2
                            && name[1..].starts_with('x')
                            && name[2..].chars().all(|c| c.is_ascii_hexdigit()))));
            if !ok {
                return Err(format!("bad entity &{name}; in {t:?}"));
            }
            rest = &after[end + 1..];
        }
        Ok(())
    }

    fn is_name_char(c: char) -> bool {
        c.is_ascii_alphanumeric() || matches!(c, ':' | '_' | '-' | '.')
    }

    fn check_xml(s: &str) -> Result<(), String> {
        let mut stack: Vec<&str> = Vec::new();
        let mut roots = 0;
        let mut i = 0;
        while i < s.len() {
            let rest = &s[i..];
            if rest.starts_with("<?") {
                if roots > 0 || !stack.is_empty() {
                    return Err("processing instruction after the root".into());
                }
                i += rest.find("?>").ok_or("unterminated <?")? + 2;
            } else if let Some(body) = rest.strip_prefix("<!--") {
                let end = body.find("-->").ok_or("unterminated comment")?;
                i += 4 + end + 3;
            } else if rest.starts_with("<!") {
                return Err("unexpected <! declaration".into());
            } else if let Some(tail) = rest.strip_prefix("</") {
                let end = tail.find('>').ok_or("unterminated end tag")?;
                let name = tail[..end].trim_end();
                match stack.pop() {
                    Some(open) if open == name => {}
                    other => return Err(format!("</{name}> closes {other:?}")),
                }
                i += 2 + end + 1;
            } else if let Some(tail) = rest.strip_prefix('<') {
                let name_len = tail.find(|c: char| !is_name_char(c)).unwrap_or(tail.len());
                if name_len == 0 {
                    return Err(format!("bad tag at byte {i}"));
                }
                let name = &tail[..name_len];
                if stack.is_empty() {
                    roots += 1;
                    if roots > 1 {
                        return Err(format!("second root element <{name}>"));
                    }
                }
                let mut j = name_len;
                let mut attrs: Vec<&str> = Vec::new();
                loop {
                    let t = &tail[j..];
                    let ws = t.len() - t.trim_start().len();
                    let t = &t[ws..];
                    j += ws;
                    if t.starts_with("/>") {
                        j += 2;
                        break;
                    }
                    if t.starts_with('>') {
                        j += 1;
                        stack.push(name);
                        break;
                    }
                    if ws == 0 {
                        return Err(format!("no space before attribute in <{name}>"));
                    }
                    let an = t.find(|c: char| !is_name_char(c)).unwrap_or(t.len());
                    if an == 0 {
                        return Err(format!(
                            "bad attribute in <{name}>: {:?}",
                            &t[..t.len().min(20)]
                        ));
                    }
                    let aname = &t[..an];
                    if attrs.contains(&aname) {
                        return Err(format!("duplicate attribute {aname} in <{name}>"));
                    }
                    attrs.push(aname);
                    let t2 = &t[an..];
                    let q = t2
                        .strip_prefix('=')
                        .ok_or(format!("attribute {aname} without ="))?;
                    let quote = q.chars().next().ok_or("eof in attribute")?;
                    if quote != '"' && quote != '\'' {
                        return Err(format!("unquoted attribute {aname}"));
                    }
                    let vend = q[1..]
                        .find(quote)
                        .ok_or(format!("unterminated value of {aname}"))?;
                    let value = &q[1..1 + vend];
                    if value.contains('<') {
                        return Err(format!("'<' in value of {aname}"));
                    }
                    check_entities(value)?;
                    j += an + 1 + 1 + vend + 1;
                }
                i += 1 + j;
            } else {
                let end = rest.find('<').unwrap_or(rest.len());
                let text = &rest[..end];
                if stack.is_empty() && !text.trim().is_empty() {
                    return Err(format!("text outside the root: {:?}", text.trim()));
                }
                if text.contains('>') {
                    return Err(format!("raw '>' in text {text:?}"));
                }
                check_entities(text)?;
                i += end;
            }
        }
        if let Some(open) = stack.last() {
            return Err(format!("<{open}> not closed"));
        }
        if roots != 1 {
            return Err("no root element".into());
        }
        Ok(())
    }

    /// Well-formed, standalone SVG 1.1 of the expected size, with no non-finite numbers.
    fn assert_valid_svg(s: &str) {
        if let Err(e) = check_xml(s) {
            panic!("not well-formed: {e}\n{s}");
        }
        assert!(
            s.contains("<svg xmlns=\"http://www.w3.org/2000/svg\""),
            "no xmlns"
        );
        assert!(s.contains("version=\"1.1\""));
        assert!(s.contains("width=\"720\" height=\"480\" viewBox=\"0 0 720 480\""));
        assert!(s.trim_end().ends_with("</svg>"));
        assert!(
            !s.contains("NaN") && !s.contains("inf"),
            "non-finite number written"
        );
        for v in numbers_in_points(s) {
            assert!(v.is_finite() && v.abs() <= PX_LIMIT, "wild coordinate {v}");
        }
    }

    /// Every number in every `points="..."` attribute.
    fn numbers_in_points(s: &str) -> Vec<f64> {
        points_attrs(s, "")
            .into_iter()
            .flatten()
            .flat_map(|(x, y)| [x, y])
            .collect()
    }

    /// The parsed `points` of every element whose tag starts with `<{tag}` (all if empty).
    fn points_attrs(s: &str, tag: &str) -> Vec<Vec<(f64, f64)>> {
        let mut out = Vec::new();
        for (k, _) in s.match_indices("points=\"") {
            let open = s[..k].rfind('<').unwrap();
            if !s[open..].starts_with(&format!("<{tag}")) {
                continue;
            }
            let v = &s[k + 8..];
            let v = &v[..v.find('"').unwrap()];
            out.push(
                v.split_whitespace()
                    .map(|p| {
                        let (x, y) = p.split_once(',').unwrap();
                        (x.parse().unwrap(), y.parse().unwrap())
                    })
                    .collect(),
            );
        }
        out
    }

    /// The caption lines (font size 10) joined by spaces.
    fn caption_text(s: &str) -> String {
        let lines: Vec<&str> = s
            .lines()
            .filter(|l| l.starts_with("<text") && l.contains("font-size=\"10\""))
            .filter_map(|l| Some(&l[l.find('>')? + 1..l.rfind("</text>")?]))
            .collect();
        lines.join(" ")
    }

    fn count(s: &str, needle: &str) -> usize {
        s.matches(needle).count()
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-9 * (1.0 + a.abs().max(b.abs()))
    }

    fn assert_ticks(lo: f64, hi: f64, target: usize, want: &[f64]) {
        let got = nice_ticks(lo, hi, target);
        assert!(
            got.len() == want.len() && got.iter().zip(want).all(|(a, b)| close(*a, *b)),
            "nice_ticks({lo}, {hi}, {target}) = {got:?}, want {want:?}"
        );
    }

    fn series(label: &str, points: Vec<(f64, f64)>) -> Series {
        Series {
            label: label.into(),
            points,
        }
    }

    // ------------------------------------------------------------------ the checker itself

    #[test]
    fn checker_rejects_malformed_xml() {
        assert!(check_xml("<svg><g></g></svg>").is_ok());
        assert!(
            check_xml("<?xml version=\"1.0\"?>\n<svg a=\"1\" b='2'><t>x &amp; y</t></svg>").is_ok()
        );
        for bad in [
            "<svg><g></svg>",
            "<svg></g>",
            "<svg a=\"1></svg>",
            "<svg a=1></svg>",
            "<svg a=\"1\" a=\"2\"/>",
            "<svg><t>a & b</t></svg>",
            "<svg><t>a < b</t></svg>",
            "<svg/><svg/>",
            "<svg>",
            "<svg a=\"<\"/>",
            "text<svg/>",
        ] {
            assert!(check_xml(bad).is_err(), "accepted {bad:?}");
        }
    }

    // ------------------------------------------------------------------ numbers and text

    #[test]
    fn fmt_sig_known_answers() {
        for (v, want) in [
            (0.0, "0"),
            (-0.0, "0"),
            (1.0, "1"),
            (1234.5678, "1235"),
            (-2.5, "-2.5"),
            (0.1 + 0.2, "0.3"),
            (0.000123456, "0.0001235"),
            (0.0000123456, "1.235e-5"),
            (9999.7, "10000"),
            (123456.0, "123500"),
            (-98765.4, "-98770"),
            (2.0e6, "2e6"),
            (1.0 / 3.0, "0.3333"),
        ] {
            assert_eq!(fmt_sig(v, 4), want, "fmt_sig({v}, 4)");
        }
        assert_eq!(fmt_sig(f64::NAN, 4), "");
        assert_eq!(fmt_sig(f64::INFINITY, 4), "");
        assert_eq!(fmt_px(12.3456), "12.35");
        assert_eq!(fmt_px(-0.001), "0");
        assert_eq!(fmt_px(40.0), "40");
        assert_eq!(fmt_px(f64::NAN), "0");
        assert_eq!(fmt_px(1e12), "100000");
    }

    #[test]
    fn escape_replaces_markup_and_drops_control_characters() {
        assert_eq!(escape("a<b & c>d"), "a&lt;b &amp; c&gt;d");
        assert_eq!(escape("\"q\" 'a'"), "&quot;q&quot; &apos;a&apos;");
        assert_eq!(escape("x\u{1}y\tz"), "xy\tz");
        assert_eq!(escape("θ₁ ±τ"), "θ₁ ±τ");
    }

    #[test]
    fn text_is_escaped_in_the_document() {
        let p = LinePlot {
            title: "cost <&> \"gait\"".into(),
            x_label: "x < 1".into(),
            y_label: "y & z".into(),
            series: vec![series("a<b>&c", vec![(0.0, 1.0), (1.0, 2.0)])],
            log_y: false,
        };
        let s = line_plot(&p);
        assert_valid_svg(&s);
        assert!(s.contains("cost &lt;&amp;&gt; &quot;gait&quot;"));
        assert!(
            s.contains("x &lt; 1") && s.contains("y &amp; z") && s.contains("a&lt;b&gt;&amp;c")
        );
        assert!(!s.contains("a<b>"));
    }

    #[test]
    fn wrap_and_truncate() {
        assert_eq!(wrap("aa bb cc dd", 5), vec!["aa bb", "cc dd"]);
        assert_eq!(wrap("", 5), Vec::<String>::new());
        assert_eq!(truncate("abcdef", 4), "abc…");
        assert_eq!(truncate("abc", 4), "abc");
    }

    // ------------------------------------------------------------------ ticks

    #[test]
    fn nice_ticks_known_answers() {
        assert_ticks(0.0, 10.0, 5, &[0.0, 2.0, 4.0, 6.0, 8.0, 10.0]);
        assert_ticks(0.0, 1.0, 5, &[0.0, 0.2, 0.4, 0.6, 0.8, 1.0]);
        assert_ticks(-0.37, 0.81, 6, &[-0.2, 0.0, 0.2, 0.4, 0.6, 0.8]);
        assert_ticks(0.0, 97.0, 4, &[0.0, 20.0, 40.0, 60.0, 80.0]);
        assert_ticks(0.0, 200.0, 4, &[0.0, 50.0, 100.0, 150.0, 200.0]);
        assert_ticks(1.0e-3, 4.2e-3, 3, &[1.0e-3, 2.0e-3, 3.0e-3, 4.0e-3]);
        assert_ticks(-3.0, -1.0, 4, &[-3.0, -2.5, -2.0, -1.5, -1.0]);
        // A constant range is padded by 10 % of the value: 4.5 .. 5.5.
        assert_ticks(5.0, 5.0, 5, &[4.6, 4.8, 5.0, 5.2, 5.4]);
        assert_eq!(nice_step(10.0, 5), 2.0);
        assert_eq!(nice_step(1.0, 10), 0.1);
        assert!(close(nice_step(0.7, 5), 0.1));
        assert!(close(nice_step(3.7, 6), 0.5));
        assert!(close(nice_step(1000.0, 4), 200.0));
        assert_eq!(nice_step(0.0, 5), 1.0);
        assert_eq!(nice_step(f64::NAN, 5), 1.0);
    }

    #[test]
    fn nice_steps_are_one_two_five() {
        let mut span = 1.0e-7;
        while span < 1.0e9 {
            for target in 1..12 {
                let step = nice_step(span, target);
                let mantissa = step / 10f64.powi(step.log10().floor() as i32);
                assert!(
                    [1.0, 2.0, 5.0, 10.0].iter().any(|m| close(mantissa, *m)),
                    "step {step} for span {span}"
                );
                let n = span / step;
                assert!(
                    n > target as f64 / 2.5 && n < target as f64 * 2.5,
                    "{n} intervals for {target}"
                );
            }
            span *= 1.37;
        }
    }

    #[test]
    fn axes_widen_to_ticks_and_label_by_step() {
        let a = Axis::nice(0.13, 0.77, 6);
        assert!(
            close(a.lo, 0.1) && close(a.hi, 0.8) && close(a.step, 0.1),
            "{a:?}"
        );
        assert_eq!(a.ticks.len(), 8);
        let labels: Vec<String> = a.ticks.iter().map(|&t| a.label(t)).collect();
        assert_eq!(
            labels,
            ["0.1", "0.2", "0.3", "0.4", "0.5", "0.6", "0.7", "0.8"]
        );
        let f = Axis::fixed(-0.6, 0.8, 7);
        assert_eq!((f.lo, f.hi), (-0.6, 0.8));
        assert_eq!(
            f.ticks.iter().map(|&t| f.label(t)).collect::<Vec<_>>(),
            ["-0.6", "-0.4", "-0.2", "0", "0.2", "0.4", "0.6", "0.8"]
        );
        let big = Axis::nice(0.0, 3.0e7, 3);
        assert_eq!(
            big.ticks.iter().map(|&t| big.label(t)).collect::<Vec<_>>(),
            ["0", "1e7", "2e7", "3e7"]
        );
        let labels = |a: &Axis| a.ticks.iter().map(|&t| a.label(t)).collect::<Vec<_>>();
        let narrow = Axis::nice(1.0 - 1e-6, 1.0 + 1e-6, 4);
        assert_eq!(
            labels(&narrow),
            [
                "0.9999990",
                "0.9999995",
                "1.0000000",
                "1.0000005",
                "1.0000010"
            ]
        );
        let tiny = Axis::nice(0.0, 3.0e-5, 3);
        assert_eq!(labels(&tiny), ["0", "1e-5", "2e-5", "3e-5"]);
        let wide = Axis::nice(1.2e6, 1.50001e6, 3);
        assert_eq!(labels(&wide), ["1.2e6", "1.3e6", "1.4e6", "1.5e6", "1.6e6"]);
    }

    #[test]
    fn log_axis_known_answers() {
        let a = Axis::log(0.03, 450.0);
        assert_eq!((a.lo, a.hi), (0.01, 1000.0));
        assert_eq!(a.ticks, [0.01, 0.1, 1.0, 10.0, 100.0, 1000.0]);
        assert_eq!(
            a.ticks.iter().map(|&t| a.label(t)).collect::<Vec<_>>(),
            ["0.01", "0.1", "1", "10", "100", "1000"]
        );
        assert_eq!(a.minor.len(), 5 * 8);
        assert!(close(a.frac(1.0).unwrap(), 0.4));
        assert_eq!(a.frac(0.0), None);
        assert_eq!(a.frac(-1.0), None);
        let wide = Axis::log(1e-9, 1e9);
        assert_eq!(wide.step, 3.0);
        assert_eq!(wide.ticks.len(), 7);
        assert!(wide.minor.is_empty());
        let one = Axis::log(2.0, 3.0);
        assert_eq!((one.lo, one.hi), (1.0, 10.0));
    }

    #[test]
    fn pad_range_handles_degenerate_input() {
        assert_eq!(pad_range(2.0, 1.0), (1.0, 2.0));
        assert_eq!(pad_range(0.0, 0.0), (-1.0, 1.0));
        let (lo, hi) = pad_range(-5.0, -5.0);
        assert!(close(lo, -5.5) && close(hi, -4.5));
        assert_eq!(pad_range(f64::NAN, 1.0), (0.0, 1.0));
        assert_eq!(pad_range(0.0, f64::INFINITY), (0.0, 1.0));
    }

    // ------------------------------------------------------------------ line plots

    #[test]
    fn line_plot_has_one_polyline_per_series_in_distinct_colours() {
        let p = LinePlot {
            title: "three".into(),
            x_label: "t".into(),
            y_label: "v".into(),
            series: (0..12)
                .map(|k| {
                    series(
                        &format!("s{k}"),
                        (0..20).map(|i| (i as f64, (i * k) as f64)).collect(),
                    )
                })
                .collect(),
            log_y: false,
        };
        let s = line_plot(&p);
        assert_valid_svg(&s);
        assert_eq!(count(&s, "<polyline"), 12);
        let styles: Vec<String> = s
            .lines()
            .filter(|l| l.starts_with("<polyline"))
            .map(|l| l[l.find("stroke=").unwrap()..].to_string())
            .collect();
        for (i, a) in styles.iter().enumerate() {
            for b in &styles[i + 1..] {
                assert_ne!(a, b, "two series drawn alike");
            }
        }
        for k in 0..12 {
            assert!(s.contains(&format!(">s{k}</text>")), "legend lacks s{k}");
        }
    }

    #[test]
    fn non_finite_values_are_skipped() {
        let p = LinePlot {
            title: "gaps".into(),
            x_label: "x".into(),
            y_label: "y".into(),
            series: vec![
                series(
                    "a",
                    vec![
                        (0.0, 1.0),
                        (1.0, f64::NAN),
                        (2.0, 3.0),
                        (f64::INFINITY, 1.0),
                        (3.0, f64::NEG_INFINITY),
                        (4.0, 2.0),
                    ],
                ),
                series("b", vec![(f64::NAN, f64::NAN)]),
            ],
            log_y: false,
        };
        let s = line_plot(&p);
        assert_valid_svg(&s);
        let polys = points_attrs(&s, "polyline");
        assert_eq!(polys.len(), 2);
        assert_eq!(polys[0].len(), 3, "finite points of a");
        assert!(polys[1].is_empty());
        // The axis came from the finite values only: 0..4 across, 1..3 up.
        let mut log = p.clone();
        log.log_y = true;
        log.series[0].points.push((5.0, 0.0));
        log.series[0].points.push((6.0, -2.0));
        let s = line_plot(&log);
        assert_valid_svg(&s);
        assert_eq!(
            points_attrs(&s, "polyline")[0].len(),
            3,
            "log axis drops y <= 0"
        );
    }

    #[test]
    fn constant_and_single_point_series_get_an_axis() {
        let p = LinePlot {
            title: "flat".into(),
            series: vec![
                series("c", vec![(0.0, 2.0), (1.0, 2.0), (2.0, 2.0)]),
                series("dot", vec![(1.0, 2.0)]),
            ],
            ..LinePlot::default()
        };
        let s = line_plot(&p);
        assert_valid_svg(&s);
        let polys = points_attrs(&s, "polyline");
        let y = polys[0][0].1;
        assert!(polys[0].iter().all(|p| p.1 == y));
        // Mid-height, not on the frame edge.
        let frame_top = 42.0;
        assert!(
            y > frame_top + 50.0 && y < HEIGHT - 100.0,
            "constant line at y = {y}"
        );
        assert!(
            s.contains(">2.20</text>") && s.contains(">1.80</text>"),
            "padded ticks around 2"
        );
        assert_eq!(count(&s, "<circle"), 1, "the lone point gets a dot");
    }

    #[test]
    fn empty_input_gives_valid_documents() {
        for s in [
            line_plot(&LinePlot::default()),
            line_plot(&LinePlot {
                series: vec![Series::default()],
                log_y: true,
                ..LinePlot::default()
            }),
            convergence_svg(&[], ""),
            probability_model_svg("q1", &[], f64::NAN, f64::NAN),
            probability_model_svg("", &[], 0.0, 0.0),
            torques_svg(&[], &[], &[], f64::NAN),
            torques_svg(&[], &[], &[vec![]], 1.0),
            zmp_svg(&[], &[], &[], &[]),
            zmp_svg(&[], &[], &[], &[Polygon::default()]),
        ] {
            assert_valid_svg(&s);
            assert!(s.contains(">no data</text>"));
        }
    }

    // ------------------------------------------------------------------ figures

    fn convergence(costs: impl Fn(f64) -> f64) -> Vec<ConvergencePoint> {
        let mut best_so_far = f64::INFINITY;
        (0..50)
            .map(|i| {
                let best = costs(i as f64);
                best_so_far = best_so_far.min(best);
                ConvergencePoint {
                    iteration: i,
                    best,
                    mean: best * 1.5,
                    best_so_far,
                }
            })
            .collect()
    }

    #[test]
    fn convergence_goes_logarithmic_only_over_two_decades() {
        let wide = convergence_svg(&convergence(|i| 1000.0 * (-i / 5.0).exp()), "EDA");
        assert_valid_svg(&wide);
        assert!(wide.contains("cost (log scale)"));
        assert_eq!(count(&wide, "<polyline"), 3);
        let narrow = convergence_svg(&convergence(|i| 50.0 - i * 0.5), "EDA");
        assert_valid_svg(&narrow);
        assert!(!narrow.contains("log scale"));
        let negative = convergence_svg(&convergence(|i| 1000.0 * (-i / 5.0).exp() - 1.0), "EDA");
        assert!(
            !negative.contains("log scale"),
            "a non-positive cost forbids the log axis"
        );
        let mut gappy = convergence(|i| 1000.0 * (-i / 5.0).exp());
        gappy[3].mean = f64::NAN;
        gappy[4].best = f64::INFINITY;
        let s = convergence_svg(&gappy, "gaps");
        assert_valid_svg(&s);
        assert!(s.contains("log scale"));
    }

    #[test]
    fn probability_model_clips_tiny_sigma_and_says_so() {
        let snaps: Vec<GaussianSnapshot> = (0..10)
            .map(|k| GaussianSnapshot {
                iteration: 20 * k,
                mean: 0.1 + 0.2 / (1.0 + k as f64),
                sigma: 0.3 * 0.4f64.powi(k as i32),
            })
            .collect();
        let s = probability_model_svg("q1", &snaps, -0.6, 0.8);
        assert_valid_svg(&s);
        assert_eq!(count(&s, "<polyline"), 10);
        // The axis stops at 20, the 1-2-5 number below the peak of sigma = 1.4 rad / 100 (28.5),
        // so sigma = 0.3 * 0.4^k is clipped from k = 3 (0.0192 rad, peak 20.8) on.
        assert!(s.contains(">20</text>"), "top tick");
        let cap = caption_text(&s);
        assert!(cap.contains("the axis stops at 20 (σ = 0.02 rad)"), "{cap}");
        assert!(
            cap.contains("taller peaks are clipped at the top edge: 7 of 10 curves, marked ↑"),
            "{cap}"
        );
        assert_eq!(count(&s, " ↑</text>"), 7);
        assert!(s.contains(">iter 40: μ=0.167, σ=0.048</text>"));
        assert!(s.contains(">iter 60: μ=0.15, σ=0.019 ↑</text>"));
        assert!(s.contains(">iter 180: μ=0.12, σ=7.9e-5 ↑</text>"));
        assert!(s.contains("Probability model of q1"));
        // A narrow curve is resolved: its polyline rises off the axis.
        let last = &points_attrs(&s, "polyline")[9];
        let bottom = last.iter().map(|p| p.1).fold(f64::MIN, f64::max);
        let top = last.iter().map(|p| p.1).fold(f64::MAX, f64::min);
        assert!(bottom - top > 300.0, "peak from {bottom} to {top}");
    }

    #[test]
    fn probability_model_without_clipping_and_with_odd_snapshots() {
        let snaps = [
            GaussianSnapshot {
                iteration: 0,
                mean: 0.0,
                sigma: 0.5,
            },
            GaussianSnapshot {
                iteration: 1,
                mean: f64::NAN,
                sigma: 0.1,
            },
            GaussianSnapshot {
                iteration: 2,
                mean: 0.0,
                sigma: -1.0,
            },
            GaussianSnapshot {
                iteration: 3,
                mean: 0.2,
                sigma: 0.0,
            },
        ];
        let s = probability_model_svg("q<2>", &snaps, 1.0, -1.0);
        assert_valid_svg(&s);
        assert_eq!(
            count(&s, "<polyline"),
            2,
            "NaN mean and negative sigma skipped"
        );
        assert!(s.contains("q&lt;2&gt;"));
        assert!(s.contains("σ=0 ↑</text>"), "sigma = 0 is a clipped spike");
        let plain = probability_model_svg("q1", &snaps[..1], -1.0, 1.0);
        assert!(caption_text(&plain).contains(": 0 of 1 curves"));
    }

    #[test]
    fn torques_draw_each_joint_and_symmetric_limits() {
        let times: Vec<f64> = (0..=80).map(|i| i as f64 * 0.01).collect();
        let names: Vec<String> = ["hip", "knee", "ankle"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        let torques: Vec<Vec<f64>> = (0..4)
            .map(|j| {
                times
                    .iter()
                    .map(|t| (j as f64 + 1.0) * 0.5 * (7.0 * t).sin())
                    .collect()
            })
            .collect();
        let s = torques_svg(&times, &names, &torques, -2.94);
        assert_valid_svg(&s);
        assert_eq!(count(&s, "<polyline"), 4);
        assert!(s.contains(">joint 4</text>") && s.contains(">knee</text>"));
        assert!(s.contains("limit ±2.94"));
        let dashed: Vec<f64> = s
            .lines()
            .filter(|l| l.starts_with("<line") && l.contains("stroke-dasharray=\"6 4\""))
            .filter_map(|l| {
                let k = l.find("y1=\"")? + 4;
                l[k..l[k..].find('"')? + k].parse().ok()
            })
            .collect();
        // Two limit lines plus the legend swatch.
        assert_eq!(dashed.len(), 3, "{dashed:?}");
        let mid = 0.5 * (dashed[0] + dashed[1]);
        // The y axis is symmetric here (data and limits are), so the zero line is mid-way.
        let zero = s
            .lines()
            .find(|l| l.ends_with(">0</text>") && l.contains("text-anchor=\"end\""))
            .unwrap();
        let k = zero.find("y=\"").unwrap() + 3;
        let zy: f64 = zero[k..k + zero[k..].find('"').unwrap()].parse().unwrap();
        assert!(
            (zy - FONT_TICK * 0.35 - mid).abs() < 0.05,
            "zero at {zy}, limits around {mid}"
        );
        // Mismatched lengths are cut to the shorter.
        let short = torques_svg(&times[..10], &[], &[vec![1.0; 50]], 0.0);
        assert_valid_svg(&short);
        assert_eq!(points_attrs(&short, "polyline")[0].len(), 10);
        assert!(!short.contains("limit"));
    }

    fn square(x: f64, y: f64) -> Polygon {
        Polygon {
            label: "unit square".into(),
            vertices: vec![(x, y), (x + 1.0, y), (x + 1.0, y + 1.0), (x, y + 1.0)],
        }
    }

    #[test]
    fn zmp_axes_have_equal_scale() {
        // Wide, tall and odd-sized data boxes.
        for (zmp, offset) in [
            (vec![(0.0, 0.0), (7.0, 0.5)], (1.0, 0.0)),
            (vec![(0.0, -3.0), (0.4, 4.0)], (-0.3, 1.0)),
            (vec![(-0.05, -0.02), (0.23, 0.03)], (0.0, 0.0)),
        ] {
            let s = zmp_svg(&zmp, &[], &[], &[square(offset.0, offset.1)]);
            assert_valid_svg(&s);
            let poly = &points_attrs(&s, "polygon")[0];
            let (w, h) = (poly[1].0 - poly[0].0, poly[3].1 - poly[0].1);
            assert!(w > 0.0 && h < 0.0, "x right and y up: {poly:?}");
            assert!((w + h).abs() < 0.02, "unit square is {w} x {} px", -h);
            let chart = Chart {
                legend: vec![],
                ..Chart::default()
            };
            let bounds = (zmp[0].0, zmp[1].0, zmp[0].1, zmp[1].1);
            let f = crate::report::equal_frame(&chart, Some(bounds));
            let sx = f.px(1.0).unwrap() - f.px(0.0).unwrap();
            let sy = f.py(0.0).unwrap() - f.py(1.0).unwrap();
            assert!(
                close(sx, sy) && sx > 0.0,
                "px per unit {sx} across, {sy} up"
            );
            // All data inside the plot area.
            for &(x, y) in &zmp {
                let (px, py) = f.map((x, y)).unwrap();
                assert!(
                    px >= f.rect.x
                        && px <= f.rect.right()
                        && py >= f.rect.y
                        && py <= f.rect.bottom()
                );
            }
            assert!(close(f.x.step, f.y.step), "shared tick step");
        }
    }

    #[test]
    fn zmp_draws_paths_polygons_and_skips_nan() {
        let zmp = vec![(0.0, 0.0), (0.05, f64::NAN), (0.1, 0.01), (0.2, 0.0)];
        let desired = vec![(0.0, 0.0), (0.2, 0.0)];
        let com = vec![(0.0, 0.005), (0.2, 0.005)];
        let support = vec![
            Polygon {
                label: "double support".into(),
                vertices: vec![(-0.05, -0.07), (0.15, -0.07), (0.15, 0.07), (-0.05, 0.07)],
            },
            Polygon {
                label: String::new(),
                vertices: vec![
                    (0.1, -0.07),
                    (0.2, -0.07),
                    (f64::INFINITY, 0.0),
                    (0.2, -0.01),
                    (0.1, -0.01),
                ],
            },
        ];
        let s = zmp_svg(&zmp, &desired, &com, &support);
        assert_valid_svg(&s);
        assert_eq!(count(&s, "<polygon"), 2);
        assert_eq!(points_attrs(&s, "polygon")[1].len(), 4);
        assert_eq!(count(&s, "<polyline"), 3);
        assert_eq!(
            points_attrs(&s, "polyline")[2].len(),
            3,
            "ZMP without the NaN point"
        );
        assert!(s.contains("fill-opacity=\"0.12\""));
        assert!(s.contains(">support 2</text>") && s.contains(">desired ZMP</text>"));
        let desired_line = s.lines().find(|l| l.starts_with("<polyline")).unwrap();
        assert!(
            desired_line.contains("stroke-dasharray"),
            "desired ZMP dashed"
        );
        // Planar data (all y = 0) still gets a sensible, equal-scale view.
        let planar = zmp_svg(&[(0.0, 0.0), (0.3, 0.0)], &[], &[], &[]);
        assert_valid_svg(&planar);
        assert!(!planar.contains("no data"));
    }

    #[test]
    fn legend_overflow_is_summarised() {
        let p = LinePlot {
            title: "many".into(),
            series: (0..40)
                .map(|k| {
                    series(
                        &format!("joint number {k} with a very long name indeed"),
                        vec![(0.0, k as f64), (1.0, 1.0)],
                    )
                })
                .collect(),
            ..LinePlot::default()
        };
        let s = line_plot(&p);
        assert_valid_svg(&s);
        assert_eq!(count(&s, "<polyline"), 40);
        assert!(s.contains("more</text>"));
        assert!(s.contains("…</text>"), "long labels cut");
    }

    // ------------------------------------------------------------------ demo pictures

    /// Realistic examples of every figure; written to `$REPORT_DEMO_DIR/*.svg` when that is set.
    #[test]
    fn demo_figures() {
        let mut figures: Vec<(&str, String)> = Vec::new();

        let mut best_so_far = f64::INFINITY;
        let conv: Vec<ConvergencePoint> = (0..200)
            .map(|i| {
                let t = i as f64;
                let noise = 1.0 + 0.3 * (t * 1.7).sin() * (t * 0.31).cos();
                let best = (0.8 + 900.0 * (-t / 18.0).exp()) * noise;
                best_so_far = best_so_far.min(best);
                ConvergencePoint {
                    iteration: i,
                    best,
                    mean: best * (2.5 + (t * 0.9).sin()),
                    best_so_far,
                }
            })
            .collect();
        figures.push((
            "convergence",
            convergence_svg(&conv, "EDA convergence (Q = 40, P = 20)"),
        ));

        let snaps: Vec<GaussianSnapshot> = (0..10)
            .map(|k| {
                let it = 20 * k;
                GaussianSnapshot {
                    iteration: it,
                    mean: 0.12 + 0.25 * (-(it as f64) / 40.0).exp(),
                    sigma: 0.25 * (-(it as f64) / 30.0).exp() + 4e-4,
                }
            })
            .collect();
        figures.push((
            "probability_model",
            probability_model_svg("q1", &snaps, -0.6, 0.8),
        ));

        let times: Vec<f64> = (0..=100).map(|i| i as f64 * 0.008).collect();
        let names: Vec<String> = [
            "hip pitch L",
            "knee L",
            "ankle pitch L",
            "hip pitch R",
            "knee R",
            "ankle pitch R",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        let torques: Vec<Vec<f64>> = (0..6)
            .map(|j| {
                let (amp, ph) = (0.6 + 0.35 * j as f64, j as f64 * 0.9);
                times
                    .iter()
                    .map(|t| {
                        amp * (std::f64::consts::TAU * t / 0.8 + ph).sin()
                            + 0.2 * (4.0 * std::f64::consts::TAU * t / 0.8).cos()
                    })
                    .collect()
            })
            .collect();
        figures.push(("torques", torques_svg(&times, &names, &torques, 2.94)));

        // Two steps of 8 cm: left foot at x = 0, right at 0.08, left at 0.16; feet 10 x 6 cm
        // centred at y = +-4 cm. Phases: double support, right single, double, left single.
        fn foot(x: f64, y: f64) -> Vec<(f64, f64)> {
            vec![
                (x - 0.05, y - 0.03),
                (x + 0.05, y - 0.03),
                (x + 0.05, y + 0.03),
                (x - 0.05, y + 0.03),
            ]
        }
        fn hull(mut pts: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
            pts.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
            let cross = |o: (f64, f64), a: (f64, f64), b: (f64, f64)| {
                (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0)
            };
            let mut h: Vec<(f64, f64)> = Vec::new();
            for pass in 0..2 {
                let start = h.len();
                let order: Vec<(f64, f64)> = if pass == 0 {
                    pts.clone()
                } else {
                    pts.iter().rev().copied().collect()
                };
                for p in order {
                    while h.len() >= start + 2 && cross(h[h.len() - 2], h[h.len() - 1], p) <= 0.0 {
                        h.pop();
                    }
                    h.push(p);
                }
                h.pop();
            }
            h
        }
        let (l0, r1, l2) = (foot(0.0, 0.04), foot(0.08, -0.04), foot(0.16, 0.04));
        let support = vec![
            Polygon {
                label: "double support 1".into(),
                vertices: hull([l0.clone(), r1.clone()].concat()),
            },
            Polygon {
                label: "single support (right)".into(),
                vertices: r1.clone(),
            },
            Polygon {
                label: "double support 2".into(),
                vertices: hull([r1.clone(), l2.clone()].concat()),
            },
            Polygon {
                label: "single support (left)".into(),
                vertices: l2.clone(),
            },
        ];
        // Desired ZMP: the middle line, foot centre to foot centre in double support, held over
        // the foot (moving 2 cm forward) in single support.
        let keys = [
            (0.0, 0.04),
            (0.08, -0.04),
            (0.1, -0.04),
            (0.16, 0.04),
            (0.18, 0.04),
        ];
        let per = 40;
        let desired: Vec<(f64, f64)> = (0..keys.len() - 1)
            .flat_map(|k| {
                (0..per).map(move |i| {
                    let s = i as f64 / per as f64;
                    let s = s * s * (3.0 - 2.0 * s);
                    (
                        keys[k].0 + (keys[k + 1].0 - keys[k].0) * s,
                        keys[k].1 + (keys[k + 1].1 - keys[k].1) * s,
                    )
                })
            })
            .chain(std::iter::once(keys[keys.len() - 1]))
            .collect();
        let zmp: Vec<(f64, f64)> = desired
            .iter()
            .enumerate()
            .map(|(i, &(x, y))| {
                let t = i as f64;
                (
                    x + 0.004 * (t * 0.37).sin(),
                    y + 0.005 * (t * 0.23).cos() - 0.002,
                )
            })
            .collect();
        let com: Vec<(f64, f64)> = (0..=160)
            .map(|i| {
                let s = i as f64 / 160.0;
                (
                    0.01 + 0.16 * s,
                    0.018 * (std::f64::consts::PI * 2.0 * s + 0.3).cos(),
                )
            })
            .collect();
        figures.push(("zmp", zmp_svg(&zmp, &desired, &com, &support)));

        let plot = LinePlot {
            title: "Line plot: sine, constant & one with gaps <demo>".into(),
            x_label: "phase [rad]".into(),
            y_label: "value".into(),
            series: vec![
                series(
                    "sin",
                    (0..=60)
                        .map(|i| (i as f64 * 0.1, (i as f64 * 0.1).sin()))
                        .collect(),
                ),
                series("constant 0.25", vec![(0.0, 0.25), (6.0, 0.25)]),
                series(
                    "with gaps",
                    (0..=60)
                        .map(|i| {
                            (
                                i as f64 * 0.1,
                                if i % 7 == 3 {
                                    f64::NAN
                                } else {
                                    0.5 * (i as f64 * 0.23).cos()
                                },
                            )
                        })
                        .collect(),
                ),
            ],
            log_y: false,
        };
        figures.push(("line_plot", line_plot(&plot)));

        // Awkward cases, to look at as well.
        figures.push(("edge_empty", zmp_svg(&[], &[], &[], &[])));
        figures.push((
            "edge_many_series",
            line_plot(&LinePlot {
                title: "40 series with long names & a tiny range".into(),
                x_label: "x".into(),
                y_label: "y".into(),
                series: (0..40)
                    .map(|k| {
                        series(
                            &format!("joint number {k} with a very long name"),
                            (0..30)
                                .map(|i| {
                                    (i as f64, 1e-6 * ((i * (k + 1)) as f64 * 0.05).sin() + 1.0)
                                })
                                .collect(),
                        )
                    })
                    .collect(),
                log_y: false,
            }),
        ));
        figures.push((
            "edge_odd_model",
            probability_model_svg(
                "q3",
                &[
                    GaussianSnapshot {
                        iteration: 0,
                        mean: 1.5,
                        sigma: 2.0,
                    },
                    GaussianSnapshot {
                        iteration: 5,
                        mean: -0.5,
                        sigma: 0.4,
                    },
                    GaussianSnapshot {
                        iteration: 9,
                        mean: 0.2,
                        sigma: 0.0,
                    },
                ],
                f64::NAN,
                f64::NAN,
            ),
        ));
        figures.push((
            "edge_linear_convergence",
            convergence_svg(
                &(0..30)
                    .map(|i| ConvergencePoint {
                        iteration: i * 1000,
                        best: 5.0 - 0.1 * i as f64,
                        mean: 6.0,
                        best_so_far: 5.0 - 0.1 * i as f64,
                    })
                    .collect::<Vec<_>>(),
                "",
            ),
        ));

        let dir = std::env::var_os("REPORT_DEMO_DIR");
        for (name, svg) in &figures {
            assert_valid_svg(svg);
            if let Some(dir) = &dir {
                std::fs::create_dir_all(dir).unwrap();
                std::fs::write(std::path::Path::new(dir).join(format!("{name}.svg")), svg).unwrap();
            }
        }
    }
}
