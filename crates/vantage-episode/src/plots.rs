//! Figures of an evaluation (vantage-viz, plotters): the paper's Fig. 5 and Figs. 6-10,
//! each with the protocol in its subtitle.

use vantage_viz::{BarSeries, ChartText, Figure, LineSeries, VizError, bar_chart, line_chart};

use crate::{EvalReport, SummaryRow};

/// What the whiskers of every evaluation plot are, for its subtitle.
const WHISKERS: &str = "whiskers: 95% Wilson intervals over the starts";

/// A row's 95% Wilson interval after `k + 1` steps, as fractions for a whisker.
fn interval(row: &SummaryRow, k: usize) -> Option<(f64, f64)> {
    row.success_interval(k).map(|ci| (ci.lo, ci.hi))
}

use crate::eval::ORACLE;

/// The protocol of `report` restricted to `object` (or `"all"`), for a subtitle:
/// objects, poses, seed, starts, step limit, the oracle's depth, and the camera and its
/// noise ([`crate::camera_summary`]: a noisy run's figures must not read as the
/// noise-free ones).
pub fn protocol(report: &EvalReport, object: &str) -> String {
    let p = &report.params;
    let starts = report
        .row(object, report.methods.first().map_or("", String::as_str))
        .map_or(0, |r| r.episodes);
    let poses = if object == "all" {
        format!(
            "{} objects ({}), {} poses each",
            p.objects.len(),
            p.object_names().join(", "),
            p.poses_per_object
        )
    } else {
        format!("{} poses of {object}", p.poses_per_object)
    };
    let oracle = if report.methods.iter().any(|m| m == ORACLE) {
        format!("; oracle: BFS to depth {}", report.oracle_depth())
    } else {
        String::new()
    };
    format!(
        "{poses}, seed {}: {starts} starts whose first view fails, the same for every method; at most {} steps{oracle}; {}",
        p.seed,
        report.max_steps,
        crate::camera_summary(&report.camera, &report.noise)
    )
}

/// The paper's Figure 5: success rate after the step limit, per object (and over
/// all objects), one bar per method. An oracle that searched less deep than the
/// step limit has no figure for it and is left out (the subtitle says so).
pub fn success_by_object(report: &EvalReport) -> Result<Figure, VizError> {
    let groups: Vec<String> = report
        .params
        .object_names()
        .into_iter()
        .chain(["all".to_string()])
        .collect();
    let series: Vec<BarSeries> = report
        .methods
        .iter()
        .filter(|m| report.reported(m, report.max_steps))
        .map(|m| BarSeries {
            name: report.label(m),
            values: groups
                .iter()
                .map(|g| {
                    report
                        .row(g, m)
                        .and_then(|r| r.success_after.last().copied())
                })
                .collect(),
            intervals: groups
                .iter()
                .map(|g| {
                    let r = report.row(g, m)?;
                    interval(r, r.success_after.len().checked_sub(1)?)
                })
                .collect(),
        })
        .collect();
    let left_out = report
        .methods
        .iter()
        .any(|m| !report.reported(m, report.max_steps));
    let subtitle = if left_out {
        format!(
            "{} (not shown: it searched only {} steps)",
            protocol(report, "all"),
            report.oracle_depth()
        )
    } else {
        protocol(report, "all")
    };
    let text = ChartText {
        title: format!("Success rate after {} steps", report.max_steps),
        subtitle: format!("{subtitle}; {WHISKERS}"),
        x_label: "object".into(),
        y_label: "success rate".into(),
        y_axis: (100.0, "%".into()),
    };
    bar_chart(&text, &groups, &series)
}

/// The paper's Figures 6-10: success rate against the number of steps for one
/// object (or `"all"`), one line per method. The oracle searched only up to its
/// depth: its line ends there (beyond it there is only a lower bound), and its
/// legend names the depth.
pub fn success_vs_steps(report: &EvalReport, object: &str) -> Result<Figure, VizError> {
    let series: Vec<LineSeries> = report
        .methods
        .iter()
        .filter_map(|m| {
            let row = report.row(object, m)?;
            let points = std::iter::once((0.0, 0.0))
                .chain(
                    row.success_after
                        .iter()
                        .zip(1..)
                        .take_while(|&(_, k)| report.reported(m, k))
                        .map(|(&v, k)| (f64::from(k), v)),
                )
                .collect::<Vec<_>>();
            // Step 0 is 0 by the start filter: no interval there.
            let intervals = std::iter::once(None)
                .chain((0..points.len().saturating_sub(1)).map(|k| interval(row, k)))
                .collect();
            Some(LineSeries {
                name: report.label(m),
                points,
                dashed_after: None,
                intervals,
            })
        })
        .collect();
    let text = ChartText {
        title: format!("{object}: success rate against steps"),
        subtitle: format!("{}; {WHISKERS}", protocol(report, object)),
        x_label: "steps".into(),
        y_label: "success rate".into(),
        y_axis: (100.0, "%".into()),
    };
    line_chart(&text, report.max_steps, &series)
}

/// [`success_by_object`] as SVG.
///
/// ```no_run
/// # let report: vantage_episode::EvalReport = unimplemented!();
/// std::fs::write("fig5.svg", vantage_episode::success_by_object_svg(&report).unwrap()).unwrap();
/// ```
pub fn success_by_object_svg(report: &EvalReport) -> Result<String, VizError> {
    success_by_object(report)?.svg()
}

/// [`success_vs_steps`] as SVG.
///
/// ```no_run
/// # let report: vantage_episode::EvalReport = unimplemented!();
/// std::fs::write("drill.svg", vantage_episode::success_vs_steps_svg(&report, "drill").unwrap()).unwrap();
/// ```
pub fn success_vs_steps_svg(report: &EvalReport, object: &str) -> Result<String, VizError> {
    success_vs_steps(report, object)?.svg()
}

#[cfg(test)]
mod tests {
    use vantage_viz::{Role, Shape, Tag};

    use super::*;
    use crate::EvalParams;

    /// A figure's subtitle, its wrapped lines joined by spaces.
    fn subtitle(fig: &Figure) -> String {
        fig.labels(Role::Subtitle)
            .map(|l| l.text.as_str())
            .collect::<Vec<_>>()
            .join(" ")
    }

    /// A report with the shipped evaluation's objects and methods (names are what
    /// the layout depends on) and made-up rates.
    fn report() -> EvalReport {
        let params = EvalParams {
            oracle_depth: 2,
            ..EvalParams::default()
        };
        // A long name and the oracle: what the layout and the dashed line depend on.
        let methods: Vec<String> = ["heuristic", "learned_aligned_paperdata", ORACLE]
            .map(String::from)
            .to_vec();
        let mut rows = Vec::new();
        for object in params.objects.iter().map(String::as_str).chain(["all"]) {
            for (m, method) in methods.iter().enumerate() {
                let rate = |k: usize| (0.1 + 0.1 * (m + k) as f64).min(1.0);
                let success_after = if method == ORACLE {
                    vec![rate(0), rate(1), rate(1), rate(1), rate(1)]
                } else {
                    (0..5).map(rate).collect()
                };
                rows.push(SummaryRow {
                    object: object.into(),
                    method: method.clone(),
                    episodes: 200,
                    success_after,
                    mean_steps: Some(2.0),
                    common_with_oracle: 0,
                    mean_steps_common: None,
                    oracle_mean_steps_common: None,
                });
            }
        }
        EvalReport {
            params,
            max_steps: 5,
            dropped: vec![],
            starts: vec![],
            methods,
            rows,
            results: vec![],
            no_revisit: true,
            camera: vantage_sim::DepthCamera::default(),
            noise: vantage_sim::NoiseModel::off(),
            timings: vec![],
        }
    }

    #[test]
    fn every_plot_names_its_protocol_and_has_a_clean_layout() {
        let r = report();
        let mut figures = vec![("fig5".to_string(), success_by_object(&r).unwrap())];
        for o in r.params.object_names().into_iter().chain(["all".into()]) {
            let fig = success_vs_steps(&r, &o).unwrap();
            figures.push((o, fig));
        }
        for (name, fig) in &figures {
            assert_eq!(
                fig.layout_problems().unwrap(),
                Vec::<String>::new(),
                "{name}"
            );
            let sub = subtitle(fig);
            assert!(
                sub.contains("200 poses") && sub.contains("seed 0") && sub.contains("200 starts"),
                "{name}: {sub}"
            );
            assert!(sub.contains("depth 2"), "{name}: {sub}");
            assert!(sub.contains(WHISKERS), "{name}: {sub}");
            assert!(
                sub.contains("camera d435_color (640x480, fx 462.0), noise off"),
                "{name}: {sub}"
            );
        }
        // A noisy run says so in every figure.
        let mut noisy = report();
        noisy.camera.intrinsics = vantage_sim::CameraModel::D435Depth.intrinsics();
        noisy.noise = vantage_sim::NoiseModel::d435(&noisy.camera.intrinsics);
        for fig in [
            success_by_object(&noisy).unwrap(),
            success_vs_steps(&noisy, "all").unwrap(),
        ] {
            assert_eq!(fig.layout_problems().unwrap(), Vec::<String>::new());
            let sub = subtitle(&fig);
            assert!(
                sub.contains("camera d435_depth (848x480, fx 433.0), noise d435"),
                "{sub}"
            );
        }
        let fig5 = &figures[0].1;
        // One whisker (three lines) per bar; the depth-2 oracle has no bar after 5 steps.
        let groups = r.params.objects.len() + 1;
        assert_eq!(fig5.count(Tag::Bar), 2 * groups);
        assert_eq!(fig5.count(Tag::Interval), 3 * fig5.count(Tag::Bar));
        let sub = subtitle(fig5);
        assert!(
            sub.contains("5 objects (square_prism, rectangular_prism, drill, glass, bowl)"),
            "{sub}"
        );
    }

    /// Regression (issues 21, 17): the depth-limited oracle was drawn flat, then
    /// dashed, beyond its depth, as if it had a figure there; its line now ends at
    /// its depth, its legend names the depth, and Fig. 5 (after 5 steps) leaves it
    /// out.
    #[test]
    fn oracle_is_not_drawn_beyond_its_depth_and_names_it() {
        let r = report();
        let fig = success_vs_steps(&r, "drill").unwrap();
        let lines: Vec<(usize, bool)> = fig
            .shapes
            .iter()
            .filter_map(|(t, s)| match (t, s) {
                (Tag::Series, Shape::Line { points, dashed, .. }) => Some((points.len(), *dashed)),
                _ => None,
            })
            .collect();
        // Steps 0..=5 for the two policies, 0..=2 for the oracle; nothing dashed.
        assert_eq!(lines, [(6, false), (6, false), (3, false)]);
        // Whiskers: 5 steps for each of the two policies, the oracle's 2 measured ones;
        // each is three lines (stem and two caps).
        assert_eq!(fig.count(Tag::Interval), 3 * (5 + 5 + 2));
        assert!(
            fig.labels(Role::Legend)
                .any(|l| l.text == "oracle (depth 2)")
        );
        let fig5 = success_by_object(&r).unwrap();
        assert!(!fig5.labels(Role::Legend).any(|l| l.text.contains("oracle")));
        let sub = subtitle(&fig5);
        assert!(sub.contains("only 2 steps"), "{sub}");
        // The table reports it to its depth only.
        let table = r.table();
        let row = table
            .lines()
            .find(|l| l.starts_with("| drill | oracle (depth 2) |"))
            .unwrap();
        let cells: Vec<&str> = row.split('|').map(str::trim).collect();
        // | object | method | n | 1..5 steps | mean steps | vs oracle |
        assert_eq!(cells[6..9], ["-", "-", "-"], "{row}");
        assert!(cells[4].ends_with(']') && cells[5].ends_with(']'), "{row}");
    }
}
