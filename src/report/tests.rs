//! The figures read back as XML (`roxmltree`): what each one draws and writes.

use super::*;

/// The parsed document, after checking it is a 720 x 480 SVG with no non-finite number.
fn parse(s: &str) -> roxmltree::Document<'_> {
    let doc = roxmltree::Document::parse(s).unwrap_or_else(|e| panic!("not well-formed: {e}\n{s}"));
    let root = doc.root_element();
    assert_eq!(root.tag_name().name(), "svg");
    assert_eq!(
        root.tag_name().namespace(),
        Some("http://www.w3.org/2000/svg")
    );
    assert_eq!(
        (
            root.attribute("width"),
            root.attribute("height"),
            root.attribute("viewBox")
        ),
        (Some("720"), Some("480"), Some("0 0 720 480"))
    );
    for n in doc.descendants() {
        for a in n.attributes() {
            assert!(
                !a.value().contains("NaN") && !a.value().contains("inf"),
                "non-finite number in {}={:?}",
                a.name(),
                a.value()
            );
        }
    }
    for p in doc.descendants().filter_map(|n| n.attribute("points")) {
        for (x, y) in points(p) {
            assert!(x.abs() <= 1e5 && y.abs() <= 1e5, "wild coordinate {x},{y}");
        }
    }
    doc
}

fn assert_valid_svg(s: &str) {
    parse(s);
}

/// The trimmed text of every `<text>`, in document order.
fn texts(doc: &roxmltree::Document) -> Vec<String> {
    doc.descendants()
        .filter(|n| n.has_tag_name("text"))
        .map(|n| n.text().unwrap_or_default().trim().to_string())
        .collect()
}

fn has_text(doc: &roxmltree::Document, t: &str) -> bool {
    texts(doc).iter().any(|x| x == t)
}

/// Every text joined by spaces: wrapped caption lines read as one sentence.
fn all_text(doc: &roxmltree::Document) -> String {
    texts(doc).join(" ")
}

fn stroke_is(n: &roxmltree::Node, colour: RGBColor) -> bool {
    n.attribute("stroke")
        .is_some_and(|s| s.eq_ignore_ascii_case(&common::hex(colour)))
}

/// The points of every `<polyline>` stroked in `colour`, in document order.
fn polylines(doc: &roxmltree::Document, colour: RGBColor) -> Vec<Vec<(f64, f64)>> {
    doc.descendants()
        .filter(|n| n.has_tag_name("polyline") && stroke_is(n, colour))
        .map(|n| points(n.attribute("points").unwrap_or_default()))
        .collect()
}

/// The points of every filled `<polygon>`.
fn polygons(doc: &roxmltree::Document) -> Vec<Vec<(f64, f64)>> {
    doc.descendants()
        .filter(|n| n.has_tag_name("polygon"))
        .map(|n| points(n.attribute("points").unwrap_or_default()))
        .collect()
}

/// The y of the tick label `label` on the y axis (right-aligned text), px.
fn y_tick(doc: &roxmltree::Document, label: &str) -> f64 {
    doc.descendants()
        .find(|n| {
            n.has_tag_name("text")
                && n.attribute("text-anchor") == Some("end")
                && n.text().is_some_and(|t| t.trim() == label)
        })
        .and_then(|n| n.attribute("y")?.parse().ok())
        .unwrap_or_else(|| panic!("no y tick {label:?}"))
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * (1.0 + a.abs().max(b.abs()))
}

// ------------------------------------------------------------------ text and styles

#[test]
fn text_is_escaped_in_the_document() {
    let names = vec!["a<b>&c".to_string(), "\"q\" 'x'".to_string()];
    let s = torques_svg(&[0.0, 1.0], &names, &[vec![1.0, 2.0], vec![0.0, 1.0]], 0.0);
    let doc = parse(&s);
    assert!(has_text(&doc, "a<b>&c") && has_text(&doc, "\"q\" 'x'"));
    assert!(!s.contains("a<b>"), "raw markup written");
    let s = probability_model_svg("q<2> & q3", &[], -1.0, 1.0);
    assert!(has_text(&parse(&s), "Probability model of q<2> & q3"));
}

#[test]
fn many_lines_differ_in_colour_or_dash() {
    let styles: Vec<(RGBColor, Option<(u32, u32)>)> = (0..30)
        .map(|i| {
            let l = nth_line(i, String::new(), Vec::new());
            (l.colour, l.dash)
        })
        .collect();
    for (i, a) in styles.iter().enumerate() {
        assert!(
            styles[i + 1..].iter().all(|b| b != a),
            "line {i} drawn like a later one"
        );
    }
    let times: Vec<f64> = (0..20).map(f64::from).collect();
    let torques: Vec<Vec<f64>> = (0..12)
        .map(|k| times.iter().map(|t| t * k as f64).collect())
        .collect();
    let names: Vec<String> = (0..12).map(|k| format!("s{k}")).collect();
    let s = torques_svg(&times, &names, &torques, 0.0);
    let doc = parse(&s);
    for k in 0..12 {
        assert!(has_text(&doc, &format!("s{k}")), "legend lacks s{k}");
    }
    // The first ten are one solid polyline of 20 points each in their own colour.
    for c in &PALETTE[2..10] {
        let lines = polylines(&doc, *c);
        assert_eq!(lines.iter().filter(|l| l.len() == 20).count(), 1, "{c:?}");
    }
}

// ------------------------------------------------------------------ data

#[test]
fn non_finite_values_are_skipped() {
    let tau = vec![1.0, f64::NAN, 3.0, 1.0, f64::NEG_INFINITY, 2.0];
    let times = [0.0, 1.0, 2.0, f64::INFINITY, 3.0, 4.0];
    let s = torques_svg(
        &times,
        &["a".into(), "b".into()],
        &[tau, vec![f64::NAN; 6]],
        0.0,
    );
    let doc = parse(&s);
    let a = polylines(&doc, PALETTE[0]);
    assert_eq!(
        a.iter().map(Vec::len).max(),
        Some(3),
        "finite points of a: {a:?}"
    );
    let b = polylines(&doc, PALETTE[1]);
    assert!(
        b.iter().all(|l| l.len() <= 2),
        "b has no finite point: {b:?}"
    );
    // A log axis drops y <= 0 as well.
    let fig = line_figure(
        (0.0, 6.0),
        (1.0, 1000.0),
        true,
        vec![Line::solid(
            "a",
            vec![
                (0.0, 1.0),
                (1.0, 10.0),
                (2.0, 0.0),
                (3.0, -2.0),
                (4.0, 1000.0),
            ],
            PALETTE[0],
            2,
        )],
    );
    let s = chart::render(&fig);
    let doc = parse(&s);
    assert_eq!(
        polylines(&doc, PALETTE[0]).iter().map(Vec::len).max(),
        Some(3)
    );
}

/// A chart of `lines` over `x` and `y`, without text.
fn line_figure(x: (f64, f64), y: (f64, f64), log_y: bool, lines: Vec<Line>) -> Figure {
    Figure {
        title: String::new(),
        x_label: String::new(),
        y_label: String::new(),
        caption: String::new(),
        axes: Axes::Ranges { x, y, log_y },
        areas: Vec::new(),
        lines,
    }
}

#[test]
fn constant_and_single_point_series_get_an_axis() {
    let fig = line_figure(
        (0.0, 2.0),
        (2.0, 2.0),
        false,
        vec![
            Line::solid("c", vec![(0.0, 2.0), (1.0, 2.0), (2.0, 2.0)], PALETTE[0], 2),
            Line::solid("dot", vec![(1.0, 2.0)], PALETTE[1], 2),
        ],
    );
    let s = chart::render(&fig);
    let doc = parse(&s);
    let line = polylines(&doc, PALETTE[0])
        .into_iter()
        .find(|l| l.len() == 3)
        .unwrap();
    let y = line[0].1;
    assert!(line.iter().all(|p| p.1 == y));
    // Mid-height (the range is padded around 2), not on the frame edge.
    assert!(
        (y - y_tick(&doc, "2")).abs() <= 1.0,
        "constant line at y = {y}"
    );
    assert!(y > 150.0 && y < 330.0, "constant line at y = {y}");
    let dots = doc
        .descendants()
        .filter(|n| {
            n.has_tag_name("circle")
                && n.attribute("fill")
                    .is_some_and(|f| f.eq_ignore_ascii_case(&common::hex(PALETTE[1])))
        })
        .count();
    assert_eq!(dots, 1, "the lone point gets a dot");
}

#[test]
fn empty_input_gives_valid_documents() {
    for s in [
        convergence_svg(&[], ""),
        probability_model_svg("q1", &[], f64::NAN, f64::NAN),
        probability_model_svg("", &[], 0.0, 0.0),
        torques_svg(&[], &[], &[], f64::NAN),
        torques_svg(&[], &[], &[vec![]], 1.0),
        zmp_svg(&[], &[], &[], &[]),
        zmp_svg(&[], &[], &[], &[Polygon::default()]),
    ] {
        assert!(has_text(&parse(&s), "no data"), "{s}");
    }
}

#[test]
fn legend_overflow_is_summarised() {
    let times = [0.0, 1.0];
    let torques: Vec<Vec<f64>> = (0..40).map(|k| vec![k as f64, 1.0]).collect();
    let names: Vec<String> = (0..40)
        .map(|k| format!("joint number {k} with a very long name indeed"))
        .collect();
    let s = torques_svg(&times, &names, &torques, 0.0);
    let doc = parse(&s);
    let t = texts(&doc);
    let more = t
        .iter()
        .find(|l| l.starts_with("… and "))
        .expect("a summary row");
    let shown = t.iter().filter(|l| l.starts_with("joint number")).count();
    assert_eq!(*more, format!("… and {} more", 40 - shown));
    assert!(shown > 10, "{shown} rows");
    assert!(
        t.iter()
            .any(|l| l.ends_with('…') && l.chars().count() == 30),
        "long labels cut"
    );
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
    let doc = parse(&wide);
    assert!(has_text(&doc, "cost (log scale)") && has_text(&doc, "EDA"));
    for (c, name) in [
        (PALETTE[0], "best of iteration"),
        (PALETTE[2], "best so far"),
    ] {
        assert_eq!(
            polylines(&doc, c).iter().filter(|l| l.len() == 50).count(),
            1,
            "{name}"
        );
        assert!(has_text(&doc, name));
    }
    assert!(has_text(&doc, "mean of iteration"));
    // Decade ticks.
    assert!(
        ["0.1", "1", "10", "100", "1000"]
            .iter()
            .all(|t| has_text(&doc, t))
    );
    let narrow = convergence_svg(&convergence(|i| 50.0 - i * 0.5), "EDA");
    assert!(has_text(&parse(&narrow), "cost"));
    assert!(!all_text(&parse(&narrow)).contains("log scale"));
    let negative = convergence_svg(&convergence(|i| 1000.0 * (-i / 5.0).exp() - 1.0), "EDA");
    assert!(
        !negative.contains("log scale"),
        "a non-positive cost forbids the log axis"
    );
    let mut gappy = convergence(|i| 1000.0 * (-i / 5.0).exp());
    gappy[3].mean = f64::NAN;
    gappy[4].best = f64::INFINITY;
    let s = convergence_svg(&gappy, "gaps");
    let doc = parse(&s);
    assert!(has_text(&doc, "cost (log scale)"));
    assert_eq!(
        polylines(&doc, PALETTE[0]).iter().map(Vec::len).max(),
        Some(49)
    );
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
    let doc = parse(&s);
    // One curve per snapshot, coloured along the ramp.
    for k in 0..10 {
        let c = ramp(k as f64 / 9.0);
        assert!(
            polylines(&doc, c).iter().any(|l| l.len() > 100),
            "curve {k}"
        );
    }
    // The axis stops at 20, the 1-2-5 number below the peak of sigma = 1.4 rad / 100 (28.5),
    // so sigma = 0.3 * 0.4^k is clipped from k = 3 (0.0192 rad, peak 20.8) on.
    assert!(has_text(&doc, "20"), "top tick");
    let text = all_text(&doc);
    assert!(
        text.contains("the axis stops at 20 (σ = 0.02 rad)"),
        "{text}"
    );
    assert!(
        text.contains("taller peaks are clipped at the top edge: 7 of 10 curves, marked ↑"),
        "{text}"
    );
    assert_eq!(texts(&doc).iter().filter(|t| t.ends_with(" ↑")).count(), 7);
    assert!(has_text(&doc, "iter 40: μ=0.167, σ=0.048"));
    assert!(has_text(&doc, "iter 60: μ=0.15, σ=0.019 ↑"));
    assert!(has_text(&doc, "iter 180: μ=0.12, σ=7.9e-5 ↑"));
    assert!(has_text(&doc, "Probability model of q1"));
    assert!(has_text(&doc, "q1 [rad]") && has_text(&doc, "Pro(q1) [1/rad]"));
    // A narrow curve is resolved: its polyline rises off the axis, to the top edge and no higher.
    let last = polylines(&doc, ramp(1.0))
        .into_iter()
        .max_by_key(Vec::len)
        .unwrap();
    let bottom = last.iter().map(|p| p.1).fold(f64::MIN, f64::max);
    let top = last.iter().map(|p| p.1).fold(f64::MAX, f64::min);
    assert!(bottom - top > 300.0, "peak from {bottom} to {top}");
    assert!(
        (top - y_tick(&doc, "20")).abs() <= 1.0,
        "clipped at the top tick, not {top}"
    );
}

#[test]
fn probability_model_without_clipping_and_with_odd_snapshots() {
    let snap = |iteration, mean, sigma| GaussianSnapshot {
        iteration,
        mean,
        sigma,
    };
    let snaps = [
        snap(0, 0.0, 0.5),
        snap(1, f64::NAN, 0.1),
        snap(2, 0.0, -1.0),
        snap(3, 0.2, 0.0),
    ];
    let s = probability_model_svg("q<2>", &snaps, 1.0, -1.0);
    let doc = parse(&s);
    let t = texts(&doc);
    assert_eq!(
        t.iter().filter(|l| l.starts_with("iter ")).count(),
        2,
        "NaN mean and negative sigma skipped"
    );
    assert!(
        t.iter().any(|l| l == "iter 3: μ=0.2, σ=0 ↑"),
        "sigma = 0 is a clipped spike"
    );
    let spike = polylines(&doc, ramp(1.0))
        .into_iter()
        .any(|l| l.len() == 2 && l[0].0 == l[1].0 && (l[0].1 - l[1].1).abs() > 300.0);
    assert!(spike, "a vertical spike from the axis to the top edge");
    let plain = probability_model_svg("q1", &snaps[..1], -1.0, 1.0);
    assert!(all_text(&parse(&plain)).contains(": 0 of 1 curves"));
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
    let doc = parse(&s);
    for c in &PALETTE[..4] {
        assert!(polylines(&doc, *c).iter().any(|l| l.len() == 81), "{c:?}");
    }
    for t in [
        "joint 4",
        "knee",
        "limit ±2.94",
        "Joint torques over one gait cycle",
        "time [s]",
        "torque [N·m]",
    ] {
        assert!(has_text(&doc, t), "{t}");
    }
    // The limits: dashes at two heights (and the legend swatch), around the zero tick.
    let mut ys: Vec<f64> = polylines(&doc, GREY)
        .iter()
        .flatten()
        .map(|p| p.1)
        .collect();
    ys.sort_by(f64::total_cmp);
    ys.dedup();
    let (low, high) = (ys[ys.len() - 1], ys[0]);
    assert!(polylines(&doc, GREY).len() > 20, "dashed");
    assert!(
        (y_tick(&doc, "0") - 0.5 * (low + high)).abs() <= 1.0,
        "limits at {high} and {low}"
    );
    // Mismatched lengths are cut to the shorter.
    let short = torques_svg(&times[..10], &[], &[vec![1.0; 50]], 0.0);
    let doc = parse(&short);
    assert_eq!(
        polylines(&doc, PALETTE[0]).iter().map(Vec::len).max(),
        Some(10)
    );
    assert!(!all_text(&doc).contains("limit"));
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
        let doc = parse(&s);
        let poly = &polygons(&doc)[0];
        let (w, h) = (poly[1].0 - poly[0].0, poly[3].1 - poly[0].1);
        assert!(w > 0.0 && h < 0.0, "x right and y up: {poly:?}");
        assert!((w + h).abs() <= 1.0, "unit square is {w} x {} px", -h);
        // The ranges: the data inside, the same units per pixel across and up.
        let (pw, ph) = (500.0, 380.0);
        let (x0, x1) = (zmp[0].0.min(offset.0), zmp[1].0.max(offset.0 + 1.0));
        let (y0, y1) = (zmp[0].1.min(offset.1), zmp[1].1.max(offset.1 + 1.0));
        let (x, y) = chart::equal_scale((x0, x1), (y0, y1), (pw, ph));
        assert!(
            close((x.1 - x.0) / (pw - 1.0), (y.1 - y.0) / (ph - 1.0)),
            "{x:?} {y:?}"
        );
        assert!(x.0 < x0 && x.1 > x1 && y.0 < y0 && y.1 > y1, "{x:?} {y:?}");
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
    let doc = parse(&s);
    let polys = polygons(&doc);
    assert_eq!(polys.len(), 2);
    assert_eq!(polys[1].len(), 4);
    let translucent = doc
        .descendants()
        .filter(|n| n.has_tag_name("polygon") && n.attribute("opacity") == Some("0.12"))
        .count();
    assert_eq!(translucent, 2);
    assert_eq!(
        polylines(&doc, PALETTE[3]).iter().map(Vec::len).max(),
        Some(3),
        "ZMP without the NaN point"
    );
    assert_eq!(
        polylines(&doc, PALETTE[0]).iter().map(Vec::len).max(),
        Some(2),
        "COM"
    );
    assert!(
        polylines(&doc, RGBColor(0x22, 0x22, 0x22)).len() > 10,
        "desired ZMP dashed"
    );
    for t in [
        "double support",
        "support 2",
        "desired ZMP",
        "COM (ground projection)",
        "ZMP",
        "x forward [m]",
        "y left [m]",
    ] {
        assert!(has_text(&doc, t), "{t}");
    }
    // Planar data (all y = 0) still gets a sensible, equal-scale view.
    let planar = zmp_svg(&[(0.0, 0.0), (0.3, 0.0)], &[], &[], &[]);
    let doc = parse(&planar);
    assert!(!has_text(&doc, "no data"));
    assert_eq!(
        polylines(&doc, PALETTE[3]).iter().map(Vec::len).max(),
        Some(2)
    );
}

fn points(s: &str) -> Vec<(f64, f64)> {
    s.split_whitespace()
        .map(|p| {
            let (x, y) = p
                .split_once(',')
                .unwrap_or_else(|| panic!("bad point {p:?}"));
            (x.parse().unwrap(), y.parse().unwrap())
        })
        .collect()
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

    // Awkward cases, to look at as well.
    figures.push(("edge_empty", zmp_svg(&[], &[], &[], &[])));
    let many: Vec<Vec<f64>> = (0..40)
        .map(|k| {
            (0..30)
                .map(|i| 1e-6 * ((i * (k + 1)) as f64 * 0.05).sin() + 1.0)
                .collect()
        })
        .collect();
    let long_names: Vec<String> = (0..40)
        .map(|k| format!("joint number {k} with a very long name"))
        .collect();
    let steps: Vec<f64> = (0..30).map(f64::from).collect();
    figures.push((
        "edge_many_series",
        torques_svg(&steps, &long_names, &many, f64::NAN),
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
