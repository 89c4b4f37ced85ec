//! Hand-written SVG plots of an episode: quality per view and the camera path on the
//! viewsphere (azimuth against polar angle).

use std::fmt::Write;

use crate::analysis::EpisodeSummary;

const W: f64 = 480.0;
const H: f64 = 320.0;
const M: f64 = 48.0;

/// Maps `v` in `[lo, hi]` to `[a, b]` (the middle when the range is empty).
fn scale(v: f64, lo: f64, hi: f64, a: f64, b: f64) -> f64 {
    if (hi - lo).abs() < 1e-12 {
        (a + b) / 2.0
    } else {
        a + (v - lo) / (hi - lo) * (b - a)
    }
}

fn frame(title: &str, xlabel: &str, ylabel: &str, ranges: [(f64, f64); 2]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" viewBox="0 0 {W} {H}" font-family="sans-serif" font-size="11">"#
    );
    let _ = writeln!(s, r#"<rect width="{W}" height="{H}" fill="white"/>"#);
    let _ = writeln!(
        s,
        r#"<text x="{}" y="18" text-anchor="middle" font-size="13">{}</text>"#,
        W / 2.0,
        escape(title)
    );
    let _ = writeln!(
        s,
        r#"<rect x="{M}" y="{M}" width="{}" height="{}" fill="none" stroke="black"/>"#,
        W - 2.0 * M,
        H - 2.0 * M
    );
    let [(x0, x1), (y0, y1)] = ranges;
    let _ = writeln!(
        s,
        r#"<text x="{}" y="{}" text-anchor="middle">{}</text>"#,
        W / 2.0,
        H - 10.0,
        escape(xlabel)
    );
    let _ = writeln!(
        s,
        r#"<text x="14" y="{}" text-anchor="middle" transform="rotate(-90 14 {})">{}</text>"#,
        H / 2.0,
        H / 2.0,
        escape(ylabel)
    );
    for (v, x, anchor) in [(x0, M, "start"), (x1, W - M, "end")] {
        let _ = writeln!(
            s,
            r#"<text x="{x}" y="{}" text-anchor="{anchor}">{v:.1}</text>"#,
            H - M + 14.0
        );
    }
    for (v, y) in [(y0, H - M), (y1, M + 10.0)] {
        let _ = writeln!(
            s,
            r#"<text x="{}" y="{y}" text-anchor="end">{v:.1}</text>"#,
            M - 4.0
        );
    }
    s
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

fn polyline(s: &mut String, pts: &[(f64, f64)], colour: &str) {
    let coords: Vec<String> = pts.iter().map(|(x, y)| format!("{x:.1},{y:.1}")).collect();
    let _ = writeln!(
        s,
        r#"<polyline points="{}" fill="none" stroke="{colour}" stroke-width="2"/>"#,
        coords.join(" ")
    );
    for (x, y) in pts {
        let _ = writeln!(
            s,
            r#"<circle cx="{x:.1}" cy="{y:.1}" r="3" fill="{colour}"/>"#
        );
    }
}

/// Best grasp quality (degrees, 0..=180) after each view.
///
/// ```
/// # use vantage_bag::analysis::EpisodeSummary;
/// let e = EpisodeSummary { object: "drill".into(), seed: 3, policy: "heuristic".into(),
///     success: true, reason: String::new(), steps: 1, directions: vec![],
///     qualities: vec![120.0, 170.0], grasp_quality: 170.0, grasp_width: 0.05,
///     step_msgs: vec![], views: 2, steps_match_result: true, start_time: 0.0, duration: 1.0 };
/// let svg = vantage_bag::plot::quality_svg(&e);
/// assert!(svg.starts_with("<svg") && svg.contains("<polyline"));
/// ```
pub fn quality_svg(e: &EpisodeSummary) -> String {
    let n = e.qualities.len().max(2) - 1;
    let mut s = frame(
        &format!(
            "{} seed {} ({}): quality per view",
            e.object, e.seed, e.policy
        ),
        "view",
        "best quality (deg)",
        [(0.0, n as f64), (0.0, 180.0)],
    );
    let pts: Vec<(f64, f64)> = e
        .qualities
        .iter()
        .enumerate()
        .map(|(i, q)| {
            (
                scale(i as f64, 0.0, n as f64, M, W - M),
                scale(q.clamp(0.0, 180.0), 0.0, 180.0, H - M, M),
            )
        })
        .collect();
    polyline(&mut s, &pts, "#1f77b4");
    s.push_str("</svg>\n");
    s
}

/// The camera's target viewpoints, azimuth (x) against polar angle (y), in degrees.
pub fn path_svg(e: &EpisodeSummary) -> String {
    let az: Vec<f64> = e.step_msgs.iter().map(|s| s.azimuth.to_degrees()).collect();
    let pol: Vec<f64> = e.step_msgs.iter().map(|s| s.polar.to_degrees()).collect();
    let range = |v: &[f64]| {
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if lo.is_finite() {
            (lo - 5.0, hi + 5.0)
        } else {
            (0.0, 1.0)
        }
    };
    let (ax0, ax1) = range(&az);
    let (p0, p1) = range(&pol);
    let mut s = frame(
        &format!(
            "{} seed {}: camera path on the viewsphere",
            e.object, e.seed
        ),
        "azimuth (deg)",
        "polar (deg)",
        [(ax0, ax1), (p0, p1)],
    );
    let pts: Vec<(f64, f64)> = az
        .iter()
        .zip(&pol)
        .map(|(a, p)| (scale(*a, ax0, ax1, M, W - M), scale(*p, p0, p1, H - M, M)))
        .collect();
    polyline(&mut s, &pts, "#d62728");
    for (st, (x, y)) in e.step_msgs.iter().zip(&pts) {
        let label = st.direction.map_or("?", |d| d.name());
        let _ = writeln!(
            s,
            r#"<text x="{:.1}" y="{:.1}" font-size="10">{} {}</text>"#,
            x + 5.0,
            y - 5.0,
            st.step_index,
            label
        );
    }
    s.push_str("</svg>\n");
    s
}
