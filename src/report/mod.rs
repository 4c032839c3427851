//! Report figures as standalone SVG 1.1 documents, drawn by hand without any plotting crate.
//!
//! Every function here is pure: plain data in, a complete SVG `String` (720 x 480 px, `viewBox`
//! set, white background) out, ready to be written to a file by `re-gait optimize` or
//! `re-gait export`. The figures follow the results section of the paper:
//!
//! - [`probability_model_svg`] — Fig. 4, the probability model `Pro(q_i)` of one key-pose variable:
//!   the Gaussian density `N(mean, sigma)` the EDA samples from, one curve per recorded iteration
//!   over the variable's range (radians), narrowing as the search converges. Peaks taller than a
//!   fixed level (set by sigma below 1 % of the range) are clipped at the top edge; the caption
//!   says so and the legend marks each clipped curve with an arrow.
//! - [`torques_svg`] — Fig. 5, the joint torques over one gait cycle, one line per joint, with
//!   the actuator limit drawn dashed at `+limit` and `-limit`.
//! - [`zmp_svg`] — Fig. 6, the ZMP trajectory of the gait in the stable region, seen from above
//!   (x forward to the right, y left upwards) at equal scale on both axes: the support polygon of
//!   each phase as a translucent outline, the desired ZMP dashed, the actual ZMP, and the COM.
//! - [`convergence_svg`] — the cost per iteration (best, mean and best-so-far), on a log axis
//!   when every cost is positive and they span more than two decades.
//! - [`line_plot`] — the general line chart the others build on.
//!
//! The conventions are shared: 1-2-5 ticks with light grid lines, the legend in a column right of
//! the plot (labels longer than 30 characters are cut), numbers written with at most 4
//! significant digits, all text XML-escaped. Non-finite values (NaN, ±inf) are skipped — the
//! lines join the neighbouring finite points — and never written; a constant series gets a
//! padded range; empty input still gives a valid document with a "no data" note. The drawing
//! engine is in [`svg`]; the stick-figure animation of a walk is in [`animation`].

pub mod animation;
pub mod svg;

use svg::{
    AxisSpec, Chart, Frame, LegendEntry, Rect, Style, Swatch, finite_bounds, fmt_sig, hline,
    nice_step, pad_range, polygon, polyline,
};

/// One line of a [`LinePlot`]: points `(x, y)` in drawing order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64)>,
}

/// A closed outline, e.g. the support polygon of one gait phase, vertices `(x, y)` in order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Polygon {
    pub label: String,
    pub vertices: Vec<(f64, f64)>,
}

/// A line chart: axes with ticks and labels, one polyline per series, a legend.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LinePlot {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
    /// Logarithmic y axis; points with y <= 0 are then skipped.
    pub log_y: bool,
}

/// The costs of one EDA iteration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConvergencePoint {
    pub iteration: u32,
    /// Lowest cost sampled in this iteration.
    pub best: f64,
    /// Mean cost of this iteration's samples.
    pub mean: f64,
    /// Lowest cost seen up to and including this iteration.
    pub best_so_far: f64,
}

/// The Gaussian model of one variable at one iteration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GaussianSnapshot {
    pub iteration: u32,
    pub mean: f64,
    pub sigma: f64,
}

/// Extra drawing for [`draw_lines`] beyond a plain [`line_plot`].
#[derive(Default)]
struct Extras {
    /// x axis over exactly this range instead of the data's nice range.
    x_fixed: Option<(f64, f64)>,
    /// y axis from this spec instead of the data.
    y_spec: Option<AxisSpec>,
    /// Values the (data-driven) y range must include.
    y_include: Vec<f64>,
    /// Horizontal reference lines.
    hlines: Vec<(f64, Style)>,
    /// Legend rows after the series.
    legend: Vec<LegendEntry>,
    caption: String,
}

/// Draws `p` with `styles[i]` for series `i` (the default series style where `styles` is short).
fn draw_lines(p: &LinePlot, styles: &[Style], extras: Extras) -> String {
    let style = |i: usize| styles.get(i).cloned().unwrap_or_else(|| Style::series(i));
    let usable = |&(x, y): &(f64, f64)| x.is_finite() && y.is_finite() && (!p.log_y || y > 0.0);
    let points = || {
        p.series
            .iter()
            .flat_map(|s| s.points.iter().copied())
            .filter(usable)
    };
    let has_data = points().next().is_some();

    let x_spec = match extras.x_fixed {
        Some((lo, hi)) => AxisSpec::Fixed(lo, hi),
        None => {
            let (lo, hi) = finite_bounds(points().map(|p| p.0)).unwrap_or((0.0, 1.0));
            AxisSpec::Nice(lo, hi)
        }
    };
    let y_spec = extras.y_spec.unwrap_or_else(|| {
        let ys = points().map(|p| p.1);
        if p.log_y {
            let (lo, hi) = finite_bounds(ys).unwrap_or((1.0, 10.0));
            AxisSpec::Log(lo, hi)
        } else {
            let (lo, hi) =
                finite_bounds(ys.chain(extras.y_include.iter().copied())).unwrap_or((0.0, 1.0));
            AxisSpec::Nice(lo, hi)
        }
    });

    let mut legend: Vec<LegendEntry> = p
        .series
        .iter()
        .enumerate()
        .map(|(i, s)| LegendEntry {
            label: if s.label.trim().is_empty() {
                format!("series {}", i + 1)
            } else {
                s.label.clone()
            },
            swatch: Swatch::Line(style(i)),
        })
        .collect();
    legend.extend(extras.legend);
    let chart = Chart {
        title: p.title.clone(),
        x_label: p.x_label.clone(),
        y_label: p.y_label.clone(),
        caption: extras.caption,
        legend,
    };
    let frame = chart.frame(x_spec, y_spec);

    let mut body = String::new();
    for (y, st) in &extras.hlines {
        hline(&mut body, &frame, *y, st);
    }
    for (i, s) in p.series.iter().enumerate() {
        polyline(
            &mut body,
            &frame,
            s.points.iter().copied().filter(usable),
            &style(i),
        );
    }
    chart.render(&frame, &body, has_data)
}

/// A line chart of `p`: 1-2-5 ticks and grid, one polyline per series in distinct colours (the
/// ten Tableau colours, then dashed variants), a legend right of the plot. Unlabelled series are
/// called "series N".
pub fn line_plot(p: &LinePlot) -> String {
    let styles: Vec<Style> = (0..p.series.len()).map(Style::series).collect();
    draw_lines(p, &styles, Extras::default())
}

/// Cost against iteration: the best and mean cost of each iteration and the best so far (bold).
/// The y axis is logarithmic when every finite cost is positive and max/min exceeds 100.
pub fn convergence_svg(points: &[ConvergencePoint], title: &str) -> String {
    let costs = || {
        points
            .iter()
            .flat_map(|p| [p.best, p.mean, p.best_so_far])
            .filter(|c| c.is_finite())
    };
    let log_y = match finite_bounds(costs()) {
        Some((lo, hi)) => costs().all(|c| c > 0.0) && hi / lo > 100.0,
        None => false,
    };
    let series = |label: &str, f: fn(&ConvergencePoint) -> f64| Series {
        label: label.to_string(),
        points: points
            .iter()
            .map(|p| (f64::from(p.iteration), f(p)))
            .collect(),
    };
    let plot = LinePlot {
        title: title.to_string(),
        x_label: "iteration".to_string(),
        y_label: if log_y { "cost (log scale)" } else { "cost" }.to_string(),
        series: vec![
            series("mean of iteration", |p| p.mean),
            series("best of iteration", |p| p.best),
            series("best so far", |p| p.best_so_far),
        ],
        log_y,
    };
    let styles = [
        Style::line(svg::PALETTE[1], 1.2).dashed("5 3"),
        Style::line(svg::PALETTE[0], 1.2),
        Style::line(svg::PALETTE[2], 2.4),
    ];
    draw_lines(&plot, &styles, Extras::default())
}

/// Height of the density of N(., sigma) at its mean.
fn pdf_peak(sigma: f64) -> f64 {
    1.0 / (sigma * (2.0 * std::f64::consts::PI).sqrt())
}

/// The largest number of the form {1, 2, 5} x 10^k not above `v` (> 0).
fn nice_floor(v: f64) -> f64 {
    let mag = 10f64.powi(v.log10().floor() as i32);
    let m = v / mag;
    let m = if m >= 5.0 - 1e-9 {
        5.0
    } else if m >= 2.0 - 1e-9 {
        2.0
    } else {
        1.0
    };
    m * mag
}

/// Points of the density of N(mean, sigma) over `[lo, hi]`: a uniform grid plus a dense one
/// (steps of sigma / 20 out to 6 sigma) around the mean, so even a very narrow peak is resolved.
fn pdf_points(mean: f64, sigma: f64, lo: f64, hi: f64) -> Vec<(f64, f64)> {
    const GRID: usize = 400;
    let mut xs: Vec<f64> = (0..=GRID)
        .map(|i| lo + (hi - lo) * i as f64 / GRID as f64)
        .collect();
    xs.extend(
        (-120..=120)
            .map(|k| mean + sigma * f64::from(k) / 20.0)
            .filter(|x| (lo..=hi).contains(x)),
    );
    xs.sort_by(f64::total_cmp);
    xs.dedup_by(|a, b| (*a - *b).abs() <= (hi - lo) * 1e-12);
    let peak = pdf_peak(sigma);
    xs.into_iter()
        .map(|x| {
            let z = (x - mean) / sigma;
            (x, peak * (-0.5 * z * z).exp())
        })
        .collect()
}

/// Colour for position `t` in 0..=1 along a ramp from light green (early) to dark purple (late),
/// after the viridis map.
fn ramp(t: f64) -> String {
    const STOPS: [(f64, f64, f64); 5] = [
        (181.0, 222.0, 43.0),
        (94.0, 201.0, 98.0),
        (33.0, 145.0, 140.0),
        (59.0, 82.0, 139.0),
        (68.0, 1.0, 84.0),
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    } * (STOPS.len() - 1) as f64;
    let i = (t.floor() as usize).min(STOPS.len() - 2);
    let f = t - i as f64;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    let mix = |p: f64, q: f64| (p + (q - p) * f).round().clamp(0.0, 255.0) as u8;
    format!(
        "#{:02x}{:02x}{:02x}",
        mix(a.0, b.0),
        mix(a.1, b.1),
        mix(a.2, b.2)
    )
}

/// A snapshot with its pdf points and its tallest visible value.
type Curve = (GaussianSnapshot, Vec<(f64, f64)>, f64);

/// Paper Fig. 4: the probability model of `variable` — the density of N(mean, sigma) of each
/// snapshot over `[lower, upper]` (radians), labelled by iteration and coloured from light (early)
/// to dark (late). Snapshots with a non-finite mean or sigma, or sigma < 0, are skipped; sigma = 0
/// is drawn as a vertical spike at the mean.
///
/// Tiny sigma is handled by clipping: the y axis stops at the 1-2-5 number just below the peak
/// height of sigma = 1 % of the range, and only when some curve is taller; those curves run out
/// of the top edge and their legend row is marked with an arrow. The caption states the rule. If
/// `[lower, upper]` is not a finite non-empty range, mean ± 4 sigma of the snapshots is used.
pub fn probability_model_svg(
    variable: &str,
    snapshots: &[GaussianSnapshot],
    lower: f64,
    upper: f64,
) -> String {
    let mut valid: Vec<GaussianSnapshot> = snapshots
        .iter()
        .copied()
        .filter(|s| s.mean.is_finite() && s.sigma.is_finite() && s.sigma >= 0.0)
        .collect();
    valid.sort_by_key(|s| s.iteration);
    let (lo, hi) = if lower.is_finite() && upper.is_finite() && lower != upper {
        (lower.min(upper), lower.max(upper))
    } else {
        finite_bounds(
            valid
                .iter()
                .flat_map(|s| [s.mean - 4.0 * s.sigma, s.mean + 4.0 * s.sigma]),
        )
        .unwrap_or((-1.0, 1.0))
    };
    let (lo, hi) = pad_range(lo, hi);
    let cap = nice_floor(pdf_peak((hi - lo) / 100.0));
    let sigma_cap = 1.0 / (cap * (2.0 * std::f64::consts::PI).sqrt());

    // Each curve with its tallest visible value (a spike for sigma = 0 counts as infinitely tall).
    let curves: Vec<Curve> = valid
        .iter()
        .map(|s| {
            if s.sigma > 0.0 {
                let pts = pdf_points(s.mean, s.sigma, lo, hi);
                let top = pts.iter().map(|p| p.1).fold(0.0, f64::max);
                (*s, pts, top)
            } else if (lo..=hi).contains(&s.mean) {
                (
                    *s,
                    vec![(s.mean, 0.0), (s.mean, f64::INFINITY)],
                    f64::INFINITY,
                )
            } else {
                (*s, Vec::new(), 0.0)
            }
        })
        .collect();
    let tallest = curves.iter().map(|c| c.2).fold(0.0, f64::max);
    let clipping = tallest > cap;
    let y_top = if clipping {
        cap
    } else if tallest > 0.0 {
        tallest
    } else {
        1.0
    };
    let n_clipped = curves.iter().filter(|c| c.2 > y_top).count();

    let n = curves.len();
    let styles: Vec<Style> = (0..n)
        .map(|i| {
            Style::line(
                &ramp(if n > 1 {
                    i as f64 / (n - 1) as f64
                } else {
                    1.0
                }),
                1.6,
            )
        })
        .collect();
    let series: Vec<Series> = curves
        .iter()
        .map(|(s, pts, top)| {
            let mut label = format!(
                "iter {}: μ={}, σ={}",
                s.iteration,
                fmt_sig(s.mean, 3),
                fmt_sig(s.sigma, 2)
            );
            if *top > y_top {
                label.push_str(" ↑");
            }
            // Values above the axis are cut just above the top edge, where the clip path hides them.
            let limit = y_top * 1.05;
            Series {
                label,
                points: pts.iter().map(|&(x, y)| (x, y.min(limit))).collect(),
            }
        })
        .collect();
    let plot = LinePlot {
        title: format!("Probability model of {variable}"),
        x_label: format!("{variable} [rad]"),
        y_label: format!("Pro({variable}) [1/rad]"),
        series,
        log_y: false,
    };
    let caption = format!(
        "Curves: density of N(μ, σ) of {variable} at each iteration, over [{}, {}] rad. \
         Peak heights are 1/(σ√(2π)); the axis stops at {} (σ = {} rad) and taller peaks are clipped \
         at the top edge: {} of {} curves, marked ↑ in the legend.",
        fmt_sig(lo, 4),
        fmt_sig(hi, 4),
        fmt_sig(cap, 3),
        fmt_sig(sigma_cap, 2),
        n_clipped,
        n
    );
    let y_spec = if clipping {
        AxisSpec::Fixed(0.0, y_top)
    } else {
        AxisSpec::Nice(0.0, y_top)
    };
    draw_lines(
        &plot,
        &styles,
        Extras {
            x_fixed: Some((lo, hi)),
            y_spec: Some(y_spec),
            caption,
            ..Extras::default()
        },
    )
}

/// Paper Fig. 5: joint torques over a gait cycle, one series per joint (`torques[j][i]` at
/// `times[i]`; extra samples on either side are ignored), named from `names` or "joint N", and
/// the torque limit dashed at `+limit` and `-limit` (if finite and non-zero; the sign is ignored).
pub fn torques_svg(times: &[f64], names: &[String], torques: &[Vec<f64>], limit: f64) -> String {
    let series: Vec<Series> = torques
        .iter()
        .enumerate()
        .map(|(j, tau)| Series {
            label: names
                .get(j)
                .cloned()
                .unwrap_or_else(|| format!("joint {}", j + 1)),
            points: times.iter().copied().zip(tau.iter().copied()).collect(),
        })
        .collect();
    let mut extras = Extras::default();
    let limit = limit.abs();
    if limit.is_finite() && limit > 0.0 {
        let st = Style::line("#444444", 1.2).dashed("6 4");
        extras.y_include = vec![-limit, limit];
        extras.hlines = vec![(limit, st.clone()), (-limit, st.clone())];
        extras.legend.push(LegendEntry {
            label: format!("limit ±{}", fmt_sig(limit, 4)),
            swatch: Swatch::Line(st),
        });
    }
    let plot = LinePlot {
        title: "Joint torques over one gait cycle".to_string(),
        x_label: "time [s]".to_string(),
        y_label: "torque [N·m]".to_string(),
        series,
        log_y: false,
    };
    let styles: Vec<Style> = (0..plot.series.len()).map(Style::series).collect();
    draw_lines(&plot, &styles, extras)
}

/// The frame for a top view at equal scale: the data box `(x_lo, x_hi, y_lo, y_hi)` (or a
/// default square) with a 6 % margin, centred in the plot rectangle and widened along one axis
/// so one data unit is the same number of pixels across and up. Both axes share one tick step.
pub(crate) fn equal_frame(chart: &Chart, bounds: Option<(f64, f64, f64, f64)>) -> Frame {
    let (x0, x1, y0, y1) = bounds.unwrap_or((-0.1, 0.1, -0.1, 0.1));
    let span = (x1 - x0).max(y1 - y0);
    let (span, x0, x1, y0, y1) = if span > 0.0 && span.is_finite() {
        (span, x0, x1, y0, y1)
    } else {
        let (a, b) = pad_range(x0, x1);
        (b - a, a, b, y0, y1)
    };
    let margin = 0.06 * span;
    let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    let (hx, hy) = (
        0.5 * (x1 - x0).max(span * 1e-3) + margin,
        0.5 * (y1 - y0).max(span * 1e-3) + margin,
    );
    let axes = |r: &Rect| {
        let scale = (r.w / (2.0 * hx)).min(r.h / (2.0 * hy)); // px per data unit
        let (wx, wy) = (r.w / (2.0 * scale), r.h / (2.0 * scale));
        let step = nice_step(70.0 / scale, 1);
        (
            svg::Axis::with_step(cx - wx, cx + wx, step),
            svg::Axis::with_step(cy - wy, cy + wy, step),
        )
    };
    let guess = chart.plot_rect(60.0);
    let (_, y) = axes(&guess);
    let rect = chart.plot_rect(Chart::left_margin(&y));
    let (x, y) = axes(&rect);
    Frame { rect, x, y }
}

/// Support-polygon colours, apart from the line colours of the paths.
const SUPPORT_COLOURS: [&str; 8] = [
    "#2ca02c", "#ff7f0e", "#17becf", "#bcbd22", "#8c564b", "#e377c2", "#7f7f7f", "#9467bd",
];

/// Paper Fig. 6: the ZMP trajectory in the stable region, top view with x forward (right) and y
/// left (up) at equal scale. Each support polygon (one per phase) is a translucent outline, then
/// the desired ZMP (dashed), the COM ground projection and the ZMP on top. Unlabelled polygons
/// are called "support N". Coordinates are in metres.
pub fn zmp_svg(
    zmp: &[(f64, f64)],
    desired: &[(f64, f64)],
    com: &[(f64, f64)],
    support: &[Polygon],
) -> String {
    let zmp_style = Style::line("#d62728", 2.0);
    let desired_style = Style::line("#222222", 1.4).dashed("6 4");
    let com_style = Style::line("#1f77b4", 1.6);
    let support_style = |i: usize| {
        let c = SUPPORT_COLOURS[i % SUPPORT_COLOURS.len()];
        Style {
            colour: c.to_string(),
            width: 1.3,
            dash: None,
            fill: Some((c.to_string(), 0.12)),
        }
    };

    let all = || {
        zmp.iter()
            .chain(desired)
            .chain(com)
            .chain(support.iter().flat_map(|p| p.vertices.iter()))
            .copied()
            .filter(|p| p.0.is_finite() && p.1.is_finite())
    };
    let bounds = finite_bounds(all().map(|p| p.0))
        .zip(finite_bounds(all().map(|p| p.1)))
        .map(|((x0, x1), (y0, y1))| (x0, x1, y0, y1));

    let mut legend: Vec<LegendEntry> = support
        .iter()
        .enumerate()
        .map(|(i, p)| LegendEntry {
            label: if p.label.trim().is_empty() {
                format!("support {}", i + 1)
            } else {
                p.label.clone()
            },
            swatch: Swatch::Area(support_style(i)),
        })
        .collect();
    legend.push(LegendEntry {
        label: "desired ZMP".into(),
        swatch: Swatch::Line(desired_style.clone()),
    });
    legend.push(LegendEntry {
        label: "COM (ground projection)".into(),
        swatch: Swatch::Line(com_style.clone()),
    });
    legend.push(LegendEntry {
        label: "ZMP".into(),
        swatch: Swatch::Line(zmp_style.clone()),
    });
    let chart = Chart {
        title: "ZMP trajectory in the support region (top view)".into(),
        x_label: "x forward [m]".into(),
        y_label: "y left [m]".into(),
        caption: String::new(),
        legend,
    };
    let frame = equal_frame(&chart, bounds);

    let mut body = String::new();
    for (i, p) in support.iter().enumerate() {
        polygon(
            &mut body,
            &frame,
            p.vertices.iter().copied(),
            &support_style(i),
        );
    }
    polyline(&mut body, &frame, desired.iter().copied(), &desired_style);
    polyline(&mut body, &frame, com.iter().copied(), &com_style);
    polyline(&mut body, &frame, zmp.iter().copied(), &zmp_style);
    chart.render(&frame, &body, bounds.is_some())
}
