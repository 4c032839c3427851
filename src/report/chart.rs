//! The chart engine behind the report figures: a [`Figure`] (title, axis labels, caption, lines
//! and filled areas in data units) drawn by the `plotters` crate's SVG backend into a 720 x 480 px
//! document.
//!
//! plotters maps the data to pixels, chooses and labels the ticks, draws the axes, grid, lines and
//! polygons, and writes the SVG (`<text>` elements with a generic font family, so no font file is
//! read). What is ours: the layout around the plot (title, a legend column on the right whose
//! labels longer than 30 characters are cut and whose rows that do not fit are summarised as
//! "… and N more", a wrapped caption underneath), tick labels with the digits the range needs, the
//! equal-scale top view, a dot for a lone point, and a "no data" note. Non-finite points (and
//! points with y <= 0 on a log axis) are left out, so a line joins the neighbouring usable points.

use super::common::{escape, fmt_sig, pad_range, truncate, wrap};
use plotters::coord::Shift;
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// Width of every figure, in pixels (also the `viewBox` width).
pub const WIDTH: u32 = 720;
/// Height of every figure, in pixels (also the `viewBox` height).
pub const HEIGHT: u32 = 480;

const FONT: FontFamily<'static> = FontFamily::SansSerif;
// plotters writes `font-size` as these sizes / 1.24.
const TITLE_SIZE: f64 = 19.0;
const AXIS_LABEL_SIZE: f64 = 15.0;
const TICK_SIZE: f64 = 13.0;
const LEGEND_SIZE: f64 = 13.0;
const CAPTION_SIZE: f64 = 12.5;
/// Height of one caption line, px.
const CAPTION_LINE: u32 = 14;
/// Longest legend label, in characters; longer labels are cut with an ellipsis.
const LEGEND_MAX_CHARS: usize = 30;
/// Width of a legend swatch, px.
const SWATCH: i32 = 22;
/// Height of a legend row and the padding inside the legend box, px.
const LEGEND_ROW: i32 = 16;
const LEGEND_PAD: i32 = 6;
/// Room for the tick labels left of the plot and under it, px.
const Y_LABEL_AREA: u32 = 72;
const X_LABEL_AREA: u32 = 48;
/// Space around the chart, px.
const MARGIN: u32 = 12;
/// Grid lines.
const GRID: RGBColor = RGBColor(0xe6, 0xe6, 0xe6);

/// A polyline through `points`, in the legend as `label` (none if empty).
#[derive(Clone, Debug, PartialEq)]
pub struct Line {
    pub label: String,
    pub points: Vec<(f64, f64)>,
    pub colour: RGBColor,
    /// Stroke width, px.
    pub width: u32,
    /// Dash length and gap, px; solid if `None`.
    pub dash: Option<(u32, u32)>,
    /// A reference (a limit), not data: a figure with only these says "no data".
    pub reference: bool,
}

impl Line {
    /// A solid line of `colour` and `width`.
    pub fn solid(
        label: impl Into<String>,
        points: Vec<(f64, f64)>,
        colour: RGBColor,
        width: u32,
    ) -> Self {
        Line {
            label: label.into(),
            points,
            colour,
            width,
            dash: None,
            reference: false,
        }
    }

    /// This line dashed: `dash` px drawn, `gap` px left out.
    pub fn dashed(mut self, dash: u32, gap: u32) -> Self {
        self.dash = Some((dash, gap));
        self
    }

    /// This line as a reference, not data.
    pub fn reference(mut self) -> Self {
        self.reference = true;
        self
    }
}

/// A closed outline with a translucent fill, in the legend as `label`.
#[derive(Clone, Debug, PartialEq)]
pub struct Area {
    pub label: String,
    pub vertices: Vec<(f64, f64)>,
    pub colour: RGBColor,
}

/// Opacity of an [`Area`]'s fill.
pub const AREA_OPACITY: f64 = 0.12;

/// How the data maps to the plot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Axes {
    /// x linear over `x`, y over `y`: linear, or logarithmic when `log_y` (then `y` is positive).
    Ranges {
        x: (f64, f64),
        y: (f64, f64),
        log_y: bool,
    },
    /// A top view at equal scale: at least the box `x` by `y`, widened along one axis so one data
    /// unit is the same number of pixels across and up.
    EqualScale { x: (f64, f64), y: (f64, f64) },
}

/// One chart: the text around the plot and what is drawn in it (areas first, then lines, both in
/// order; the legend lists them in the same order).
#[derive(Clone, Debug, PartialEq)]
pub struct Figure {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    /// Wrapped to the figure width under the plot; empty for none.
    pub caption: String,
    pub axes: Axes,
    pub areas: Vec<Area>,
    pub lines: Vec<Line>,
}

impl Figure {
    fn log_y(&self) -> bool {
        matches!(self.axes, Axes::Ranges { log_y: true, .. })
    }

    /// Whether `p` can be drawn on these axes.
    fn usable(&self, &(x, y): &(f64, f64)) -> bool {
        x.is_finite() && y.is_finite() && (!self.log_y() || y > 0.0)
    }

    fn has_data(&self) -> bool {
        self.lines
            .iter()
            .filter(|l| !l.reference)
            .flat_map(|l| &l.points)
            .chain(self.areas.iter().flat_map(|a| &a.vertices))
            .any(|p| self.usable(p))
    }

    /// The legend rows: every labelled area and line in drawing order, labels cut to
    /// [`LEGEND_MAX_CHARS`]; past `rows` rows the rest are summarised on the last row.
    fn legend(&self, rows: usize) -> Vec<Entry> {
        let areas = self
            .areas
            .iter()
            .map(|a| (&a.label, Swatch::Area(a.colour)));
        let lines = self
            .lines
            .iter()
            .map(|l| (&l.label, Swatch::Line(l.colour, l.width, l.dash)));
        let mut entries: Vec<Entry> = areas
            .chain(lines)
            .filter(|(label, _)| !label.trim().is_empty())
            .map(|(label, swatch)| Entry {
                label: truncate(label, LEGEND_MAX_CHARS),
                swatch,
            })
            .collect();
        let rows = rows.max(1);
        if entries.len() > rows {
            let more = entries.len() - (rows - 1);
            entries.truncate(rows - 1);
            entries.push(Entry {
                label: format!("… and {more} more"),
                swatch: Swatch::None,
            });
        }
        entries
    }
}

/// What a legend row shows left of its label.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Swatch {
    /// A short line: colour, width, dash.
    Line(RGBColor, u32, Option<(u32, u32)>),
    /// A small translucent box.
    Area(RGBColor),
    None,
}

/// One legend row.
#[derive(Clone, Debug, PartialEq)]
struct Entry {
    label: String,
    swatch: Swatch,
}

/// The figure as a standalone SVG document. On white, 720 x 480 px with its `viewBox`; without
/// usable data the axes are drawn around a "no data" note.
pub fn render(fig: &Figure) -> String {
    let mut svg = String::new();
    // The SVG backend writes into the string and cannot fail, nor can plotters' built-in font
    // metrics; a layout error would be ours, and is then shown in the picture, not panicked on.
    if let Err(e) = draw(fig, &mut svg) {
        return format!(
            "<svg width=\"{WIDTH}\" height=\"{HEIGHT}\" viewBox=\"0 0 {WIDTH} {HEIGHT}\" \
             xmlns=\"http://www.w3.org/2000/svg\"><text x=\"20\" y=\"40\">drawing failed: {}</text></svg>\n",
            escape(&e.to_string())
        );
    }
    svg
}

type Area2<'a> = DrawingArea<SVGBackend<'a>, Shift>;
type DrawResult = Result<(), DrawingAreaErrorKind<std::io::Error>>;

/// Text colour.
const INK: RGBColor = RGBColor(0x22, 0x22, 0x22);
/// Colour of the "no data" note.
const NOTE_INK: RGBColor = RGBColor(0x88, 0x88, 0x88);

fn font(size: f64) -> TextStyle<'static> {
    (FONT, size).into_font().color(&INK)
}

fn draw(fig: &Figure, svg: &mut String) -> DrawResult {
    let root = SVGBackend::with_string(svg, (WIDTH, HEIGHT)).into_drawing_area();
    root.fill(&WHITE)?;
    let caption_font = font(CAPTION_SIZE);
    let chars = ((f64::from(WIDTH) - 40.0) / (CAPTION_SIZE / 1.24 * 0.55)) as usize;
    let caption = wrap(&fig.caption, chars);
    let caption_h = if caption.is_empty() {
        0
    } else {
        CAPTION_LINE * caption.len() as u32 + 8
    };
    let (upper, lower) = root.split_vertically(HEIGHT - caption_h);
    for (i, line) in caption.iter().enumerate() {
        lower.draw_text(line, &caption_font, (20, (CAPTION_LINE * i as u32) as i32))?;
    }
    let upper = if fig.title.trim().is_empty() {
        upper.margin(10, 0, 0, 0)
    } else {
        upper.titled(
            &fig.title,
            (FONT, TITLE_SIZE, FontStyle::Bold).into_font().color(&INK),
        )?
    };

    let legend_font = font(LEGEND_SIZE);
    let plot_h = upper.dim_in_pixel().1 as i32 - 2 * MARGIN as i32 - X_LABEL_AREA as i32;
    let legend = fig.legend(((plot_h - 8) / LEGEND_ROW).max(1) as usize);
    let widest = legend
        .iter()
        .map(|e| {
            upper
                .estimate_text_size(&e.label, &legend_font)
                .map(|(w, _)| w)
        })
        .try_fold(0, |m, w| w.map(|w| m.max(w)))?;
    let legend_w = if legend.is_empty() {
        0
    } else {
        widest + SWATCH as u32 + 2 * LEGEND_PAD as u32 + 6
    };
    let (upper, legend_area) = upper.split_horizontally(WIDTH - legend_w);
    draw_legend(&legend_area, &legend)?;

    match fig.axes {
        Axes::Ranges { x, y, log_y: false } => plot(&upper, fig, x, pad(y)),
        Axes::Ranges { x, y, log_y: true } => {
            let (lo, hi) = log_range(y);
            plot(&upper, fig, x, (lo..hi).log_scale())
        }
        Axes::EqualScale { x, y } => {
            let (w, h) = builder(&upper)
                .build_cartesian_2d(0f64..1f64, 0f64..1f64)?
                .plotting_area()
                .dim_in_pixel();
            let (x, y) = equal_scale(x, y, (f64::from(w), f64::from(h)));
            plot(&upper, fig, x, y.0..y.1)
        }
    }?;
    root.present()
}

/// The legend column, from the top of the plot down, in a light frame.
fn draw_legend(area: &Area2, entries: &[Entry]) -> DrawResult {
    if entries.is_empty() {
        return Ok(());
    }
    let (w, _) = area.dim_in_pixel();
    let top = MARGIN as i32;
    let bottom = top + LEGEND_ROW * entries.len() as i32 + 2 * LEGEND_PAD;
    area.draw(&Rectangle::new(
        [(0, top), (w as i32 - 6, bottom)],
        BLACK.mix(0.3).stroke_width(1),
    ))?;
    let text = font(LEGEND_SIZE).pos(Pos::new(HPos::Left, VPos::Center));
    for (i, e) in entries.iter().enumerate() {
        let y = top + LEGEND_PAD + LEGEND_ROW * i as i32 + LEGEND_ROW / 2;
        let (x0, x1) = (LEGEND_PAD, LEGEND_PAD + SWATCH);
        match e.swatch {
            Swatch::Line(colour, width, None) => area.draw(&PathElement::new(
                vec![(x0, y), (x1, y)],
                colour.stroke_width(width),
            ))?,
            Swatch::Line(colour, width, Some((dash, gap))) => {
                area.draw(&DashedPathElement::new(
                    vec![(x0, y), (x1, y)],
                    dash,
                    gap,
                    colour.stroke_width(width),
                ))?
            }
            Swatch::Area(colour) => {
                area.draw(&Rectangle::new(
                    [(x0, y - 5), (x1, y + 5)],
                    colour.mix(AREA_OPACITY).filled(),
                ))?;
                area.draw(&Rectangle::new(
                    [(x0, y - 5), (x1, y + 5)],
                    colour.stroke_width(1),
                ))?
            }
            Swatch::None => {}
        }
        area.draw_text(&e.label, &text, (x1 + 6, y))?;
    }
    Ok(())
}

fn builder<'a, 'b>(area: &'a Area2<'b>) -> ChartBuilder<'a, 'b, SVGBackend<'b>> {
    let mut b = ChartBuilder::on(area);
    b.margin(MARGIN)
        .x_label_area_size(X_LABEL_AREA)
        .y_label_area_size(Y_LABEL_AREA);
    b
}

fn pad((lo, hi): (f64, f64)) -> std::ops::Range<f64> {
    let (lo, hi) = pad_range(lo, hi);
    lo..hi
}

/// The decades enclosing a positive range (1..10 if it is not one).
fn log_range((lo, hi): (f64, f64)) -> (f64, f64) {
    if lo.is_finite() && hi.is_finite() && lo > 0.0 && hi > 0.0 {
        let (lo, hi) = (lo.min(hi), lo.max(hi));
        let (e0, mut e1) = (lo.log10().floor(), hi.log10().ceil());
        if e1 <= e0 {
            e1 = e0 + 1.0;
        }
        (10f64.powf(e0), 10f64.powf(e1))
    } else {
        (1.0, 10.0)
    }
}

/// The box `x` by `y` with a 6 % margin, centred and widened along one axis to the aspect of a
/// plot of `w` by `h` px, so one unit is as many pixels across as up.
pub(crate) fn equal_scale(
    x: (f64, f64),
    y: (f64, f64),
    (w, h): (f64, f64),
) -> ((f64, f64), (f64, f64)) {
    let (x0, x1) = pad_range(x.0, x.1);
    let (y0, y1) = if y.0.is_finite() && y.1.is_finite() && y.1 >= y.0 {
        y
    } else {
        (0.0, 0.0)
    };
    let span = (x1 - x0).max(y1 - y0);
    let margin = 0.06 * span;
    let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    let hx = 0.5 * (x1 - x0) + margin;
    let hy = 0.5 * (y1 - y0).max(span * 1e-3) + margin;
    // Units per pixel: the larger of the two needs, so the whole box fits.
    let upp = (2.0 * hx / (w - 1.0)).max(2.0 * hy / (h - 1.0));
    let (wx, wy) = (0.5 * upp * (w - 1.0), 0.5 * upp * (h - 1.0));
    ((cx - wx, cx + wx), (cy - wy, cy + wy))
}

/// A tick label with the significant digits the axis range needs (up to 1/100 of its span), and
/// rounding noise around zero written as 0.
fn tick_label(v: f64, (lo, hi): (f64, f64)) -> String {
    let span = (hi - lo).abs();
    if v.abs() <= span * 1e-9 {
        return "0".to_string();
    }
    let big = lo.abs().max(hi.abs());
    let sig = (big.log10().floor() - (span / 100.0).log10().floor()) as i64 + 1;
    fmt_sig(v, sig.clamp(2, 15) as usize)
}

fn plot<Y>(area: &Area2, fig: &Figure, x: (f64, f64), y: Y) -> DrawResult
where
    Y: AsRangedCoord<Value = f64>,
    Y::CoordDescType: ValueFormatter<f64>,
{
    let x = pad(x);
    let mut chart = builder(area).build_cartesian_2d(x.clone(), y)?;
    let y_range = chart.y_range();
    let log_y = fig.log_y();
    let x_tick = |v: &f64| tick_label(*v, (x.start, x.end));
    let y_tick = |v: &f64| {
        if log_y {
            fmt_sig(*v, 3)
        } else {
            tick_label(*v, (y_range.start, y_range.end))
        }
    };
    chart
        .configure_mesh()
        .x_desc(fig.x_label.as_str())
        .y_desc(fig.y_label.as_str())
        .axis_desc_style(font(AXIS_LABEL_SIZE))
        .label_style(font(TICK_SIZE))
        .x_label_formatter(&x_tick)
        .y_label_formatter(&y_tick)
        .bold_line_style(GRID)
        .light_line_style(TRANSPARENT)
        .axis_style(BLACK.mix(0.8))
        .x_labels(8)
        .y_labels(8)
        .draw()?;

    for a in &fig.areas {
        let vertices: Vec<(f64, f64)> = a
            .vertices
            .iter()
            .copied()
            .filter(|p| fig.usable(p))
            .collect();
        let mut outline = vertices.clone();
        outline.extend(vertices.first().copied());
        chart.draw_series(std::iter::once(plotters::element::Polygon::new(
            vertices,
            a.colour.mix(AREA_OPACITY).filled(),
        )))?;
        chart.draw_series(std::iter::once(PathElement::new(
            outline,
            a.colour.stroke_width(1),
        )))?;
    }
    for l in &fig.lines {
        let points: Vec<(f64, f64)> = l.points.iter().copied().filter(|p| fig.usable(p)).collect();
        let style = l.colour.stroke_width(l.width);
        match l.dash {
            None => chart.draw_series(LineSeries::new(points.iter().copied(), style))?,
            Some((dash, gap)) => chart.draw_series(DashedLineSeries::new(
                points.iter().copied(),
                dash,
                gap,
                style,
            ))?,
        };
        if let [p] = points[..] {
            chart.draw_series(std::iter::once(Circle::new(
                p,
                l.width + 2,
                l.colour.filled(),
            )))?;
        }
    }
    if !fig.has_data() {
        let (w, h) = chart.plotting_area().dim_in_pixel();
        let note = (FONT, 17.0)
            .into_font()
            .color(&NOTE_INK)
            .pos(Pos::new(HPos::Center, VPos::Center));
        chart.plotting_area().strip_coord_spec().draw_text(
            "no data",
            &note,
            (w as i32 / 2, h as i32 / 2),
        )?;
    }
    Ok(())
}
