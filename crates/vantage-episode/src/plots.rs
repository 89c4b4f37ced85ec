//! SVG figures of an evaluation, written by hand (no plotting dependency).

use std::fmt::Write as _;

use crate::EvalReport;

const PALETTE: [&str; 8] = [
    "#4e79a7", "#f28e2b", "#59a14f", "#e15759", "#76b7b2", "#edc948", "#b07aa1", "#9c755f",
];
const W: f64 = 760.0;
const H: f64 = 420.0;
const LEFT: f64 = 60.0;
const RIGHT: f64 = 170.0;
const TOP: f64 = 40.0;
const BOTTOM: f64 = 60.0;

fn header(out: &mut String, title: &str) {
    let _ = writeln!(
        out,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" viewBox="0 0 {W} {H}" font-family="sans-serif" font-size="12">"#
    );
    let _ = writeln!(out, r#"<rect width="{W}" height="{H}" fill="white"/>"#);
    let _ = writeln!(
        out,
        r#"<text x="{}" y="22" text-anchor="middle" font-size="15">{}</text>"#,
        W / 2.0,
        escape(title)
    );
}

/// Y axis from 0 to 100 % with grid lines.
fn y_axis(out: &mut String) {
    let plot_h = H - TOP - BOTTOM;
    for k in 0..=5 {
        let y = H - BOTTOM - plot_h * f64::from(k) / 5.0;
        let _ = writeln!(
            out,
            r##"<line x1="{LEFT}" y1="{y}" x2="{}" y2="{y}" stroke="#ddd"/>"##,
            W - RIGHT
        );
        let _ = writeln!(
            out,
            r#"<text x="{}" y="{}" text-anchor="end">{}%</text>"#,
            LEFT - 6.0,
            y + 4.0,
            k * 20
        );
    }
    let _ = writeln!(
        out,
        r#"<text x="16" y="{}" transform="rotate(-90 16 {})" text-anchor="middle">success rate</text>"#,
        TOP + plot_h / 2.0,
        TOP + plot_h / 2.0
    );
}

fn legend(out: &mut String, methods: &[String]) {
    for (i, m) in methods.iter().enumerate() {
        let y = TOP + 10.0 + 20.0 * i as f64;
        let x = W - RIGHT + 15.0;
        let _ = writeln!(
            out,
            r#"<rect x="{x}" y="{}" width="14" height="14" fill="{}"/>"#,
            y - 11.0,
            PALETTE[i % 8]
        );
        let _ = writeln!(
            out,
            r#"<text x="{}" y="{y}">{}</text>"#,
            x + 20.0,
            escape(m)
        );
    }
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// The paper's Figure 5: success rate after the step limit, per object (and over
/// all objects), one bar per method.
///
/// ```no_run
/// # let report: vantage_episode::EvalReport = unimplemented!();
/// std::fs::write("fig5.svg", vantage_episode::success_by_object_svg(&report)).unwrap();
/// ```
pub fn success_by_object_svg(report: &EvalReport) -> String {
    let mut out = String::new();
    header(
        &mut out,
        &format!("Success rate after {} steps", report.max_steps),
    );
    y_axis(&mut out);
    let groups: Vec<&str> = report
        .params
        .objects
        .iter()
        .map(String::as_str)
        .chain(["all"])
        .collect();
    let plot_w = W - LEFT - RIGHT;
    let plot_h = H - TOP - BOTTOM;
    let group_w = plot_w / groups.len() as f64;
    let bar_w = group_w * 0.8 / report.methods.len().max(1) as f64;
    for (g, object) in groups.iter().enumerate() {
        let x0 = LEFT + group_w * g as f64 + group_w * 0.1;
        for (m, method) in report.methods.iter().enumerate() {
            let Some(row) = report.row(object, method) else {
                continue;
            };
            let v = row.success_after.last().copied().unwrap_or(0.0);
            let h = plot_h * v;
            let x = x0 + bar_w * m as f64;
            let _ = writeln!(
                out,
                r#"<rect x="{x:.1}" y="{:.1}" width="{:.1}" height="{h:.1}" fill="{}"><title>{} {}: {:.1}%</title></rect>"#,
                H - BOTTOM - h,
                bar_w * 0.92,
                PALETTE[m % 8],
                escape(object),
                escape(method),
                100.0 * v
            );
        }
        let _ = writeln!(
            out,
            r#"<text x="{:.1}" y="{}" text-anchor="middle">{}</text>"#,
            LEFT + group_w * (g as f64 + 0.5),
            H - BOTTOM + 18.0,
            escape(object)
        );
    }
    legend(&mut out, &report.methods);
    out.push_str("</svg>\n");
    out
}

/// The paper's Figures 6-10: success rate against the number of steps for one
/// object (or `"all"`), one line per method.
///
/// ```no_run
/// # let report: vantage_episode::EvalReport = unimplemented!();
/// std::fs::write("drill.svg", vantage_episode::success_vs_steps_svg(&report, "drill")).unwrap();
/// ```
pub fn success_vs_steps_svg(report: &EvalReport, object: &str) -> String {
    let mut out = String::new();
    let n = report
        .row(object, report.methods.first().map_or("", String::as_str))
        .map_or(0, |r| r.episodes);
    header(
        &mut out,
        &format!("{object}: success rate against steps ({n} starts)"),
    );
    y_axis(&mut out);
    let plot_w = W - LEFT - RIGHT;
    let plot_h = H - TOP - BOTTOM;
    let steps = report.max_steps.max(1);
    let x_of = |k: u32| LEFT + plot_w * f64::from(k) / f64::from(steps);
    for k in 0..=steps {
        let _ = writeln!(
            out,
            r#"<text x="{:.1}" y="{}" text-anchor="middle">{k}</text>"#,
            x_of(k),
            H - BOTTOM + 18.0
        );
    }
    let _ = writeln!(
        out,
        r#"<text x="{:.1}" y="{}" text-anchor="middle">steps</text>"#,
        LEFT + plot_w / 2.0,
        H - 18.0
    );
    for (m, method) in report.methods.iter().enumerate() {
        let Some(row) = report.row(object, method) else {
            continue;
        };
        let mut points = format!("{:.1},{:.1}", x_of(0), H - BOTTOM);
        for (k, v) in row.success_after.iter().enumerate() {
            let _ = write!(
                points,
                " {:.1},{:.1}",
                x_of(k as u32 + 1),
                H - BOTTOM - plot_h * v
            );
        }
        let _ = writeln!(
            out,
            r#"<polyline points="{points}" fill="none" stroke="{}" stroke-width="2.5"><title>{}</title></polyline>"#,
            PALETTE[m % 8],
            escape(method)
        );
    }
    legend(&mut out, &report.methods);
    out.push_str("</svg>\n");
    out
}
