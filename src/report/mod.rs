//! Report figures as standalone SVG documents, drawn with the `plotters` crate.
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
//!
//! The conventions are shared (the `chart` module): plotters' ticks and grid, tick labels with
//! the digits the range needs, the legend in a column right of the plot (labels longer than 30
//! characters are cut), numbers in legends and captions written with at most 4 significant digits.
//! Non-finite values (NaN, ±inf) are skipped — the lines join the neighbouring finite points — and
//! never written; a constant series gets a padded range; empty input still gives a valid document
//! with a "no data" note. The stick-figure animation of a walk is in [`animation`]; what both share
//! (palette, formatting) is in the `common` module.

pub mod animation;
mod chart;
pub(crate) mod common;

use chart::{Area, Axes, Figure, Line};
use common::{GREY, PALETTE, finite_bounds, fmt_sig, pad_range};
use plotters::style::RGBColor;
use plotters::style::colors::colormaps::ViridisRGB;

/// A closed outline, e.g. the support polygon of one gait phase, vertices `(x, y)` in order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Polygon {
    pub label: String,
    pub vertices: Vec<(f64, f64)>,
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

/// Dash patterns used once the palette has been cycled through, so series 0 and 10 still differ.
const CYCLE_DASHES: [Option<(u32, u32)>; 3] = [None, Some((7, 3)), Some((2, 2))];

/// Line `i` of a chart of many (the joints): palette colour, then dashed variants after ten.
fn nth_line(i: usize, label: String, points: Vec<(f64, f64)>) -> Line {
    let line = Line::solid(label, points, PALETTE[i % PALETTE.len()], 2);
    match CYCLE_DASHES[(i / PALETTE.len()) % CYCLE_DASHES.len()] {
        Some((dash, gap)) => line.dashed(dash, gap),
        None => line,
    }
}

/// The finite range of `values`, padded by 4 % of its span on both ends so no
/// line runs along the frame; `(0, 1)` without finite values.
fn data_range(values: impl IntoIterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = finite_bounds(values).unwrap_or((0.0, 1.0));
    let (lo, hi) = pad_range(lo, hi);
    let pad = 0.04 * (hi - lo);
    (lo - pad, hi + pad)
}

/// The x range of the lines' finite points.
fn x_range(lines: &[Line]) -> (f64, f64) {
    let xs = lines
        .iter()
        .flat_map(|l| &l.points)
        .filter(|p| p.1.is_finite())
        .map(|p| p.0);
    finite_bounds(xs).unwrap_or((0.0, 1.0))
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
    let series = |f: fn(&ConvergencePoint) -> f64| -> Vec<(f64, f64)> {
        points
            .iter()
            .map(|p| (f64::from(p.iteration), f(p)))
            .collect()
    };
    let lines = vec![
        Line::solid("mean of iteration", series(|p| p.mean), PALETTE[1], 1).dashed(5, 3),
        Line::solid("best of iteration", series(|p| p.best), PALETTE[0], 1),
        Line::solid("best so far", series(|p| p.best_so_far), PALETTE[2], 3),
    ];
    let y = if log_y {
        finite_bounds(costs()).unwrap_or((1.0, 10.0))
    } else {
        data_range(costs())
    };
    chart::render(&Figure {
        title: title.to_string(),
        x_label: "iteration".to_string(),
        y_label: if log_y { "cost (log scale)" } else { "cost" }.to_string(),
        caption: String::new(),
        axes: Axes::Ranges {
            x: x_range(&lines),
            y,
            log_y,
        },
        areas: Vec::new(),
        lines,
    })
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

/// Colour for position `t` in 0..=1 along the viridis map from light green (early) to dark
/// purple (late).
fn ramp(t: f64) -> RGBColor {
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    ViridisRGB::get_color(0.85 * (1.0 - t))
}

/// A snapshot with its pdf points and its tallest visible value.
type Curve = (GaussianSnapshot, Vec<(f64, f64)>, f64);

/// Paper Fig. 4: the probability model of `variable` — the density of N(mean, sigma) of each
/// snapshot over `[lower, upper]` (radians), labelled by iteration and coloured from light (early)
/// to dark (late). Snapshots with a non-finite mean or sigma, or sigma < 0, are skipped; sigma = 0
/// is drawn as a vertical spike at the mean.
///
/// Tiny sigma is handled by clipping: the y axis stops at the 1-2-5 number just below the peak
/// height of sigma = 1 % of the range, and only when some curve is taller; those curves run along
/// the top edge and their legend row is marked with an arrow. The caption states the rule. If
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
                (*s, vec![(s.mean, 0.0), (s.mean, f64::MAX)], f64::INFINITY)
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
        tallest * 1.05
    } else {
        1.0
    };
    let n_clipped = curves.iter().filter(|c| c.2 > y_top).count();

    let n = curves.len();
    let lines: Vec<Line> = curves
        .iter()
        .enumerate()
        .map(|(i, (s, pts, top))| {
            let mut label = format!(
                "iter {}: μ={}, σ={}",
                s.iteration,
                fmt_sig(s.mean, 3),
                fmt_sig(s.sigma, 2)
            );
            if *top > y_top {
                label.push_str(" ↑");
            }
            let t = if n > 1 {
                i as f64 / (n - 1) as f64
            } else {
                1.0
            };
            // Values above the axis run along its top edge.
            let points = pts.iter().map(|&(x, y)| (x, y.min(y_top))).collect();
            Line::solid(label, points, ramp(t), 2)
        })
        .collect();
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
    chart::render(&Figure {
        title: format!("Probability model of {variable}"),
        x_label: format!("{variable} [rad]"),
        y_label: format!("Pro({variable}) [1/rad]"),
        caption,
        axes: Axes::Ranges {
            x: (lo, hi),
            y: (0.0, y_top),
            log_y: false,
        },
        areas: Vec::new(),
        lines,
    })
}

/// Paper Fig. 5: joint torques over a gait cycle, one series per joint (`torques[j][i]` at
/// `times[i]`; extra samples on either side are ignored), named from `names` or "joint N", and
/// the torque limit dashed at `+limit` and `-limit` (if finite and non-zero; the sign is ignored).
pub fn torques_svg(times: &[f64], names: &[String], torques: &[Vec<f64>], limit: f64) -> String {
    let mut lines: Vec<Line> = torques
        .iter()
        .enumerate()
        .map(|(j, tau)| {
            let label = names
                .get(j)
                .cloned()
                .unwrap_or_else(|| format!("joint {}", j + 1));
            nth_line(
                j,
                label,
                times.iter().copied().zip(tau.iter().copied()).collect(),
            )
        })
        .collect();
    let x = x_range(&lines);
    let mut ys: Vec<f64> = lines.iter().flat_map(|l| &l.points).map(|p| p.1).collect();
    let limit = limit.abs();
    let has_data = lines
        .iter()
        .flat_map(|l| &l.points)
        .any(|p| p.0.is_finite() && p.1.is_finite());
    if limit.is_finite() && limit > 0.0 {
        ys.extend([-limit, limit]);
        // The limit lines span the data's time range, or the empty axis without data.
        let (x0, x1) = if has_data { x } else { pad_range(x.0, x.1) };
        for (sign, label) in [
            (1.0, format!("limit ±{}", fmt_sig(limit, 4))),
            (-1.0, String::new()),
        ] {
            let at = sign * limit;
            lines.push(
                Line::solid(label, vec![(x0, at), (x1, at)], GREY, 1)
                    .dashed(6, 4)
                    .reference(),
            );
        }
    }
    chart::render(&Figure {
        title: "Joint torques over one gait cycle".to_string(),
        x_label: "time [s]".to_string(),
        y_label: "torque [N·m]".to_string(),
        caption: String::new(),
        axes: Axes::Ranges {
            x,
            y: data_range(ys),
            log_y: false,
        },
        areas: Vec::new(),
        lines,
    })
}

/// Support-polygon colours (palette indices), apart from the line colours of the paths.
const SUPPORT_COLOURS: [usize; 8] = [2, 1, 9, 8, 5, 6, 7, 4];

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
    let areas: Vec<Area> = support
        .iter()
        .enumerate()
        .map(|(i, p)| Area {
            label: if p.label.trim().is_empty() {
                format!("support {}", i + 1)
            } else {
                p.label.clone()
            },
            vertices: p.vertices.clone(),
            colour: PALETTE[SUPPORT_COLOURS[i % SUPPORT_COLOURS.len()]],
        })
        .collect();
    let lines = vec![
        Line::solid(
            "desired ZMP",
            desired.to_vec(),
            RGBColor(0x22, 0x22, 0x22),
            1,
        )
        .dashed(6, 4),
        Line::solid("COM (ground projection)", com.to_vec(), PALETTE[0], 2),
        Line::solid("ZMP", zmp.to_vec(), PALETTE[3], 2),
    ];
    let all = || {
        zmp.iter()
            .chain(desired)
            .chain(com)
            .chain(support.iter().flat_map(|p| p.vertices.iter()))
            .filter(|p| p.0.is_finite() && p.1.is_finite())
    };
    let (x, y) = match (
        finite_bounds(all().map(|p| p.0)),
        finite_bounds(all().map(|p| p.1)),
    ) {
        (Some(x), Some(y)) => (x, y),
        _ => ((-0.1, 0.1), (-0.1, 0.1)),
    };
    chart::render(&Figure {
        title: "ZMP trajectory in the support region (top view)".into(),
        x_label: "x forward [m]".into(),
        y_label: "y left [m]".into(),
        caption: String::new(),
        axes: Axes::EqualScale { x, y },
        areas,
        lines,
    })
}

#[cfg(test)]
mod tests;
