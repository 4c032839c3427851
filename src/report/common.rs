//! What the charts and the animation share: the palette, number and text formatting for SVG, and
//! the range of finite data.
//!
//! Everything is a pure function of its inputs. Non-finite values never reach a picture: the
//! formatters give an empty string or 0 for them, and [`finite_bounds`] skips them.

use plotters::style::RGBColor;

/// Ten distinguishable line colours (the Tableau 10 palette): blue, orange, green, red, purple,
/// brown, pink, grey, olive, cyan.
pub const PALETTE: [RGBColor; 10] = [
    RGBColor(0x1f, 0x77, 0xb4),
    RGBColor(0xff, 0x7f, 0x0e),
    RGBColor(0x2c, 0xa0, 0x2c),
    RGBColor(0xd6, 0x27, 0x28),
    RGBColor(0x94, 0x67, 0xbd),
    RGBColor(0x8c, 0x56, 0x4b),
    RGBColor(0xe3, 0x77, 0xc2),
    RGBColor(0x7f, 0x7f, 0x7f),
    RGBColor(0xbc, 0xbd, 0x22),
    RGBColor(0x17, 0xbe, 0xcf),
];

/// Dark grey, for reference lines and the trunk of the stick figure.
pub const GREY: RGBColor = RGBColor(0x55, 0x55, 0x55);

/// `c` as an SVG colour, `#rrggbb`.
pub fn hex(c: RGBColor) -> String {
    format!("#{:02x}{:02x}{:02x}", c.0, c.1, c.2)
}

/// Pixel coordinates are clamped to this magnitude so a wild value cannot blow up the file.
const PX_LIMIT: f64 = 1.0e5;

/// Mean advance of one character of the sans-serif font, in ems; used to size legends.
const CHAR_EM: f64 = 0.58;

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
/// `123456 -> "123500"`, `0.000123456 -> "0.0001235"`, `-2.5 -> "-2.5"`; scientific (`"1.5e-5"`,
/// `"2e6"`) below 1e-4 and from 1e6 on. Non-finite input gives an empty string, so it can never
/// print as `NaN` or `inf`.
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

/// A pixel coordinate rounded to 0.1 px, trailing `.0` dropped, never `-0`; clamped to ±1e5,
/// and 0 for a non-finite value.
pub fn fmt_px(v: f64) -> String {
    let v = if v.is_finite() {
        v.clamp(-PX_LIMIT, PX_LIMIT)
    } else {
        0.0
    };
    let s = format!("{v:.1}");
    let s = s.strip_suffix(".0").unwrap_or(&s);
    if s == "-0" { "0".into() } else { s.into() }
}

/// Estimated rendered width of `s` at font size `size`, in pixels.
pub fn text_width(s: &str, size: f64) -> f64 {
    s.chars().count() as f64 * size * CHAR_EM
}

/// `s` cut to at most `max` characters, ending in an ellipsis when cut.
pub fn truncate(s: &str, max: usize) -> String {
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
pub fn wrap(s: &str, width: usize) -> Vec<String> {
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

#[cfg(test)]
mod tests {
    use super::*;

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
    }

    #[test]
    fn fmt_px_rounds_to_a_tenth() {
        assert_eq!(fmt_px(12.34), "12.3");
        assert_eq!(fmt_px(12.0), "12");
        assert_eq!(fmt_px(-0.04), "0");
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
    fn wrap_and_truncate() {
        assert_eq!(wrap("aa bb cc dd", 5), vec!["aa bb", "cc dd"]);
        assert_eq!(wrap("", 5), Vec::<String>::new());
        assert_eq!(truncate("abcdef", 4), "abc…");
        assert_eq!(truncate("abc", 4), "abc");
    }

    #[test]
    fn ranges_of_finite_values() {
        assert_eq!(
            finite_bounds([2.0, f64::NAN, -1.0, f64::INFINITY]),
            Some((-1.0, 2.0))
        );
        assert_eq!(finite_bounds([f64::NAN]), None);
        assert_eq!(pad_range(2.0, 1.0), (1.0, 2.0));
        assert_eq!(pad_range(0.0, 0.0), (-1.0, 1.0));
        let (lo, hi) = pad_range(-5.0, -5.0);
        assert!((lo + 5.5).abs() < 1e-12 && (hi + 4.5).abs() < 1e-12);
        assert_eq!(pad_range(f64::NAN, 1.0), (0.0, 1.0));
        assert_eq!(pad_range(0.0, f64::INFINITY), (0.0, 1.0));
    }

    #[test]
    fn palette_colours_are_distinct_hex() {
        assert_eq!(hex(PALETTE[0]), "#1f77b4");
        for (i, a) in PALETTE.iter().enumerate() {
            assert!(PALETTE[i + 1..].iter().all(|b| b != a));
        }
    }
}
