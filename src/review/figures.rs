//! The paper's review figures drawn with plotters, each as PNG (BitMapBackend) and SVG
//! (SVGBackend): held-out accuracy per day per hand with the phase boundary (Fig. 8), task
//! times over days with a least-squares line per condition (Fig. 5), teleoperation against
//! shared autonomy with sd whiskers (Fig. 7, Table 1), and SUS with its interpretive
//! thresholds over the median NASA-TLX per day by condition (Fig. 10).
//!
//! Text is drawn with DejaVu Sans compiled into the binary (plotters' `ab_glyph` font
//! backend), so figures render the same on a machine without any system font.

use std::error::Error;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::{FontStyle, register_font};

use super::questionnaire::SUS_THRESHOLDS;
use super::report::Review;
use crate::autonomy::Condition;
use crate::signal::Arm;

/// DejaVu Sans (Bitstream Vera licence, `assets/fonts/LICENSE-DejaVu.txt`).
static FONT_TTF: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// The family every text style here names; registered once per process.
const FAMILY: &str = "sans-serif";

/// A figure could not be drawn or written.
#[derive(Debug, thiserror::Error)]
#[error("{}: {message}", path.display())]
pub struct FigureError {
    pub path: PathBuf,
    pub message: String,
}

/// The figures of the review.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FigureKind {
    /// Fig. 8.
    AccuracyByDay,
    /// Fig. 5.
    TaskTimes,
    /// Fig. 7 / Table 1.
    AutonomyComparison,
    /// Fig. 10.
    Questionnaires,
}

impl FigureKind {
    pub const ALL: [FigureKind; 4] = [
        FigureKind::AccuracyByDay,
        FigureKind::TaskTimes,
        FigureKind::AutonomyComparison,
        FigureKind::Questionnaires,
    ];

    /// File name without extension.
    pub fn stem(self) -> &'static str {
        match self {
            FigureKind::AccuracyByDay => "accuracy_by_day",
            FigureKind::TaskTimes => "task_times",
            FigureKind::AutonomyComparison => "autonomy_comparison",
            FigureKind::Questionnaires => "questionnaires",
        }
    }

    /// Why the figure would be empty, if it would.
    pub fn missing(self, r: &Review) -> Option<&'static str> {
        let empty = match self {
            FigureKind::AccuracyByDay => !r
                .days
                .iter()
                .any(|d| d.arms.iter().any(|a| a.test_accuracy_pct.is_some())),
            FigureKind::TaskTimes => r.trends.is_empty(),
            FigureKind::AutonomyComparison => !r.autonomy.iter().any(|a| a.time_s.is_some()),
            FigureKind::Questionnaires => r.survey_days.is_empty(),
        };
        empty.then_some(match self {
            FigureKind::AccuracyByDay => "no day has a trained model",
            FigureKind::TaskTimes => "no completed task trial",
            FigureKind::AutonomyComparison => "no completed task trial",
            FigureKind::Questionnaires => "no questionnaire",
        })
    }

    fn size(self, r: &Review) -> (u32, u32) {
        match self {
            FigureKind::TaskTimes => {
                let (rows, cols) = grid(r.trends_tasks().len());
                (460 * cols as u32, 340 * rows as u32)
            }
            FigureKind::AutonomyComparison => {
                (900u32.max(180 * tasks_with_times(r).len() as u32), 540)
            }
            FigureKind::Questionnaires => (900, 720),
            FigureKind::AccuracyByDay => (900, 540),
        }
    }
}

/// What [`write_figures`] did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FiguresWritten {
    /// PNG then SVG of each figure drawn.
    pub files: Vec<PathBuf>,
    /// Figures left out, and why.
    pub skipped: Vec<(FigureKind, &'static str)>,
}

/// Draws every figure that has data into `dir` (created if missing) as `<stem>.png` and
/// `<stem>.svg`.
pub fn write_figures(r: &Review, dir: &Path) -> Result<FiguresWritten, FigureError> {
    std::fs::create_dir_all(dir).map_err(|e| FigureError {
        path: dir.to_path_buf(),
        message: e.to_string(),
    })?;
    let mut out = FiguresWritten::default();
    for kind in FigureKind::ALL {
        if let Some(why) = kind.missing(r) {
            out.skipped.push((kind, why));
            continue;
        }
        out.files.extend(write_figure(r, kind, dir)?);
    }
    Ok(out)
}

/// One figure as PNG and SVG; returns both paths.
pub fn write_figure(r: &Review, kind: FigureKind, dir: &Path) -> Result<[PathBuf; 2], FigureError> {
    let png = dir.join(format!("{}.png", kind.stem()));
    let svg = dir.join(format!("{}.svg", kind.stem()));
    let fail = |path: &Path| {
        let path = path.to_path_buf();
        move |e: Box<dyn Error>| FigureError {
            path,
            message: e.to_string(),
        }
    };
    ensure_font().map_err(fail(&png))?;
    let size = kind.size(r);
    {
        let root = BitMapBackend::new(&png, size).into_drawing_area();
        draw(kind, &root, r)
            .and_then(|()| root.present().map_err(Into::into))
            .map_err(fail(&png))?;
    }
    {
        let root = SVGBackend::new(&svg, size).into_drawing_area();
        draw(kind, &root, r)
            .and_then(|()| root.present().map_err(Into::into))
            .map_err(fail(&svg))?;
    }
    Ok([png, svg])
}

fn ensure_font() -> Result<(), Box<dyn Error>> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| register_font(FAMILY, FontStyle::Normal, FONT_TTF).is_ok());
    if ok {
        Ok(())
    } else {
        Err("the embedded DejaVu Sans font does not parse".into())
    }
}

type Drawn = Result<(), Box<dyn Error>>;

fn draw<DB: DrawingBackend>(kind: FigureKind, root: &DrawingArea<DB, Shift>, r: &Review) -> Drawn
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    match kind {
        FigureKind::AccuracyByDay => accuracy(root, r),
        FigureKind::TaskTimes => task_times(root, r),
        FigureKind::AutonomyComparison => autonomy(root, r),
        FigureKind::Questionnaires => questionnaires(root, r),
    }
}

/// matplotlib's tab10, which most readers know from the paper's own plots.
const TAB10: [RGBColor; 5] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];

/// The minor grid, faint enough not to compete with the data.
const LIGHT_GRID: RGBColor = RGBColor(242, 242, 242);

fn arm_colour(a: Arm) -> RGBColor {
    match a {
        Arm::Left => TAB10[0],
        Arm::Right => RGBColor(214, 39, 40),
    }
}

fn condition_colour(c: Condition) -> RGBColor {
    let i = Condition::ALL.iter().position(|x| *x == c).unwrap_or(0);
    TAB10[i % TAB10.len()]
}

fn font(size: u32) -> TextStyle<'static> {
    (FAMILY, size).into_font().into()
}

/// Labels only at whole days.
fn day_label(x: &f64) -> String {
    if (x - x.round()).abs() < 1e-6 && *x >= 1.0 {
        format!("{}", x.round() as i64)
    } else {
        String::new()
    }
}

fn day_range(r: &Review) -> std::ops::Range<f64> {
    0.5..(r.days.len().max(1) as f64 + 0.5)
}

/// Rows and columns of a grid of `n` panels.
fn grid(n: usize) -> (usize, usize) {
    let cols = (n as f64).sqrt().ceil().max(1.0) as usize;
    (n.div_ceil(cols).max(1), cols)
}

fn tasks_with_times(r: &Review) -> Vec<&str> {
    let mut t: Vec<&str> = r
        .autonomy
        .iter()
        .filter(|a| a.time_s.is_some())
        .map(|a| a.task.as_str())
        .collect();
    t.dedup();
    t
}

impl Review {
    /// Tasks that have a trend row, in table order.
    fn trends_tasks(&self) -> Vec<&str> {
        let mut t: Vec<&str> = self.trends.iter().map(|t| t.task.as_str()).collect();
        t.dedup();
        t
    }
}

/// Runs of consecutive days that have a value, so a line does not bridge a day without one.
fn runs(points: &[(u32, Option<f64>)]) -> Vec<Vec<(f64, f64)>> {
    let mut out: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut cur = Vec::new();
    for &(d, v) in points {
        match v {
            Some(v) => cur.push((f64::from(d), v)),
            None if !cur.is_empty() => out.push(std::mem::take(&mut cur)),
            None => {}
        }
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

fn accuracy<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, r: &Review) -> Drawn
where
    DB::ErrorType: 'static,
{
    let lowest = r
        .days
        .iter()
        .flat_map(|d| d.arms.iter().filter_map(|a| a.test_accuracy_pct))
        .fold(100.0f64, f64::min);
    let y_min = ((lowest - 5.0) / 10.0).floor().clamp(0.0, 9.0) * 10.0;
    let mut chart = ChartBuilder::on(root)
        .caption(
            format!("Held-out test accuracy per day: {}", r.user),
            font(22),
        )
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .build_cartesian_2d(day_range(r), y_min..100.0)?;
    chart
        .configure_mesh()
        .x_desc("study day")
        .y_desc("held-out accuracy (%)")
        .x_labels(r.days.len() + 2)
        .x_label_formatter(&day_label)
        .label_style(font(14))
        .axis_desc_style(font(16))
        .light_line_style(LIGHT_GRID)
        .draw()?;
    if let Some(b) = r.phase_boundary() {
        let x = f64::from(b) - 0.5;
        chart.draw_series(DashedLineSeries::new(
            [(x, y_min), (x, 100.0)],
            8,
            5,
            BLACK.mix(0.6).stroke_width(2),
        ))?;
        let top = 100.0 - (100.0 - y_min) * 0.04;
        chart.draw_series([
            Text::new("← exploratory", (x - 0.1, top), font(14).pos(right_top())),
            Text::new("standardized →", (x + 0.1, top), font(14)),
        ])?;
    }
    for &arm in &r.arms {
        let colour = arm_colour(arm);
        let values: Vec<(u32, Option<f64>)> = r
            .days
            .iter()
            .map(|d| (d.index, d.arm(arm).and_then(|a| a.test_accuracy_pct)))
            .collect();
        for run in runs(&values) {
            chart.draw_series(LineSeries::new(run, colour.stroke_width(2)))?;
        }
        let name = format!("{} hand", arm.name());
        chart
            .draw_series(
                values
                    .iter()
                    .filter_map(|&(d, v)| v.map(|v| (f64::from(d), v)))
                    .map(|p| Circle::new(p, 5, colour.filled())),
            )?
            .label(name)
            .legend(move |(x, y)| Circle::new((x + 10, y), 5, colour.filled()));
    }
    legend(&mut chart, SeriesLabelPosition::LowerRight)
}

fn right_top() -> Pos {
    Pos::new(HPos::Right, VPos::Top)
}

fn legend<'a, DB: DrawingBackend + 'a, X: Ranged, Y: Ranged>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<X, Y>>,
    at: SeriesLabelPosition,
) -> Drawn
where
    DB::ErrorType: 'static,
{
    chart
        .configure_series_labels()
        .position(at)
        .label_font(font(14))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.4))
        .draw()?;
    Ok(())
}

fn task_times<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, r: &Review) -> Drawn
where
    DB::ErrorType: 'static,
{
    let tasks = r.trends_tasks();
    let (rows, cols) = grid(tasks.len());
    let panels = root.split_evenly((rows, cols));
    for (task, panel) in tasks.iter().zip(panels.iter()) {
        let trends: Vec<_> = r.trends.iter().filter(|t| t.task == *task).collect();
        let top = trends
            .iter()
            .flat_map(|t| t.points.iter().map(|p| p.1))
            .fold(0.0f64, f64::max);
        let mut chart = ChartBuilder::on(panel)
            .caption(*task, font(18))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(55)
            .build_cartesian_2d(day_range(r), 0.0..(top * 1.15).max(1.0))?;
        chart
            .configure_mesh()
            .x_desc("study day")
            .y_desc("task time (s)")
            .x_labels(r.days.len() + 2)
            .x_label_formatter(&day_label)
            .label_style(font(12))
            .axis_desc_style(font(13))
            .light_line_style(LIGHT_GRID)
            .draw()?;
        for t in trends {
            let colour = condition_colour(t.condition);
            let label = match t.slope_s_per_day {
                Some(s) => format!("{} ({s:+.0} s/day)", t.condition),
                None => t.condition.to_string(),
            };
            chart
                .draw_series(
                    t.points
                        .iter()
                        .map(|&(d, s)| Circle::new((f64::from(d), s), 4, colour.filled())),
                )?
                .label(label)
                .legend(move |(x, y)| Circle::new((x + 10, y), 4, colour.filled()));
            let (a, b) = (f64::from(t.first_day), f64::from(t.last_day));
            if let (Some(ya), Some(yb)) = (t.at(a), t.at(b)) {
                chart.draw_series(LineSeries::new([(a, ya), (b, yb)], colour.stroke_width(2)))?;
            }
        }
        legend(&mut chart, SeriesLabelPosition::UpperRight)?;
    }
    Ok(())
}

fn autonomy<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, r: &Review) -> Drawn
where
    DB::ErrorType: 'static,
{
    let tasks = tasks_with_times(r);
    let mut conditions: Vec<Condition> = r
        .autonomy
        .iter()
        .filter(|a| a.time_s.is_some())
        .map(|a| a.condition)
        .collect();
    conditions.sort();
    conditions.dedup();
    let top = r
        .autonomy
        .iter()
        .filter_map(|a| a.time_s.map(|m| m.mean + m.sd.unwrap_or(0.0)))
        .fold(0.0f64, f64::max);
    let n = tasks.len() as f64;
    let names: Vec<String> = tasks.iter().map(|t| t.to_string()).collect();
    let task_label = move |x: &f64| {
        let i = x.round();
        if (x - i).abs() < 1e-6 && i >= 0.0 {
            names.get(i as usize).cloned().unwrap_or_default()
        } else {
            String::new()
        }
    };
    let mut chart = ChartBuilder::on(root)
        .caption(
            "Completed task times: teleoperation vs shared autonomy (mean ± sd)",
            font(20),
        )
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .build_cartesian_2d(-0.5..(n - 0.5), 0.0..(top * 1.2).max(1.0))?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(tasks.len() * 2 + 1)
        .x_label_formatter(&task_label)
        .y_desc("task time (s)")
        .label_style(font(14))
        .axis_desc_style(font(16))
        .light_line_style(LIGHT_GRID)
        .draw()?;
    let k = conditions.len().max(1) as f64;
    let width = 0.8 / k;
    for (ci, &c) in conditions.iter().enumerate() {
        let colour = condition_colour(c);
        let bars: Vec<(f64, f64, Option<f64>, usize)> = tasks
            .iter()
            .enumerate()
            .filter_map(|(ti, t)| {
                let row = r
                    .autonomy
                    .iter()
                    .find(|a| a.task == *t && a.condition == c)?;
                let m = row.time_s?;
                let x = ti as f64 - 0.4 + width * (ci as f64 + 0.5);
                Some((x, m.mean, m.sd, m.n))
            })
            .collect();
        chart
            .draw_series(bars.iter().map(|&(x, mean, _, _)| {
                Rectangle::new(
                    [(x - width * 0.45, 0.0), (x + width * 0.45, mean)],
                    colour.filled(),
                )
            }))?
            .label(c.to_string())
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 16, y + 5)], colour.filled()));
        chart.draw_series(bars.iter().filter_map(|&(x, mean, sd, _)| {
            let sd = sd?;
            Some(ErrorBar::new_vertical(
                x,
                mean - sd,
                mean,
                mean + sd,
                BLACK.stroke_width(2),
                10,
            ))
        }))?;
        chart.draw_series(bars.iter().map(|&(x, mean, sd, n)| {
            Text::new(
                format!("n={n}"),
                (x, mean + sd.unwrap_or(0.0) + top * 0.03),
                font(13).pos(Pos::new(HPos::Center, VPos::Bottom)),
            )
        }))?;
    }
    legend(&mut chart, SeriesLabelPosition::UpperRight)
}

fn questionnaires<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, r: &Review) -> Drawn
where
    DB::ErrorType: 'static,
{
    let (upper, lower) = root.split_vertically(root.dim_in_pixel().1 * 55 / 100);
    let mut conditions: Vec<Condition> = r.survey_days.iter().map(|s| s.condition).collect();
    conditions.sort();
    conditions.dedup();
    let series = |c: Condition, f: &dyn Fn(&super::report::SurveyDay) -> Option<f64>| {
        let v: Vec<(u32, Option<f64>)> = r
            .survey_days
            .iter()
            .filter(|s| s.condition == c)
            .map(|s| (s.day, f(s)))
            .collect();
        v
    };

    let mut sus = ChartBuilder::on(&upper)
        .caption(
            format!("System Usability Scale per day: {}", r.user),
            font(20),
        )
        .margin(12)
        .x_label_area_size(35)
        .y_label_area_size(60)
        .build_cartesian_2d(day_range(r), 0.0..100.0)?;
    sus.configure_mesh()
        .x_labels(r.days.len() + 2)
        .x_label_formatter(&day_label)
        .y_desc("SUS score")
        .label_style(font(13))
        .axis_desc_style(font(15))
        .light_line_style(LIGHT_GRID)
        .draw()?;
    let right = day_range(r).end;
    for (t, name) in SUS_THRESHOLDS {
        sus.draw_series(DashedLineSeries::new(
            [(day_range(r).start, t), (right, t)],
            6,
            4,
            BLACK.mix(0.35).stroke_width(1),
        ))?;
        // 68 and 71 lie close: "average" goes under its line, the others over theirs
        let (y, v) = if t < 70.0 && t > 60.0 {
            (t - 1.0, VPos::Top)
        } else {
            (t + 1.0, VPos::Bottom)
        };
        sus.draw_series([Text::new(
            format!("{name} ({t})"),
            (right - 0.05, y),
            font(12).pos(Pos::new(HPos::Right, v)),
        )])?;
    }
    for &c in &conditions {
        plot_condition(&mut sus, c, &series(c, &|s| s.sus_mean))?;
    }
    legend(&mut sus, SeriesLabelPosition::LowerLeft)?;

    let mut tlx = ChartBuilder::on(&lower)
        .caption("Median NASA-TLX workload (7-point) per day", font(18))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(day_range(r), 1.0..7.0)?;
    tlx.configure_mesh()
        .x_labels(r.days.len() + 2)
        .x_label_formatter(&day_label)
        .x_desc("study day")
        .y_desc("TLX median")
        .label_style(font(13))
        .axis_desc_style(font(15))
        .light_line_style(LIGHT_GRID)
        .draw()?;
    for &c in &conditions {
        plot_condition(&mut tlx, c, &series(c, &|s| s.tlx_median))?;
    }
    legend(&mut tlx, SeriesLabelPosition::UpperRight)
}

fn plot_condition<'a, DB: DrawingBackend + 'a>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    c: Condition,
    values: &[(u32, Option<f64>)],
) -> Drawn
where
    DB::ErrorType: 'static,
{
    let colour = condition_colour(c);
    for run in runs(values) {
        chart.draw_series(LineSeries::new(run, colour.stroke_width(2)))?;
    }
    chart
        .draw_series(
            values.iter().filter_map(|&(d, v)| {
                v.map(|v| Circle::new((f64::from(d), v), 5, colour.filled()))
            }),
        )?
        .label(c.to_string())
        .legend(move |(x, y)| Circle::new((x + 10, y), 5, colour.filled()));
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::review::report::tests::records;

    #[test]
    fn every_figure_is_a_png_and_an_svg_with_its_series() {
        let dir = tempfile::tempdir().unwrap();
        let r = Review::from_records(records()).unwrap();
        let out = write_figures(&r, &dir.path().join("fig")).unwrap();
        assert!(out.skipped.is_empty(), "{:?}", out.skipped);
        assert_eq!(out.files.len(), 8);
        for f in out.files.iter().filter(|f| f.extension().unwrap() == "png") {
            let bytes = std::fs::read(f).unwrap();
            assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{}", f.display());
            assert!(
                bytes.len() > 10_000,
                "{}: {} bytes",
                f.display(),
                bytes.len()
            );
        }
        let svg = |stem: &str| {
            std::fs::read_to_string(dir.path().join("fig").join(format!("{stem}.svg"))).unwrap()
        };
        let acc = svg("accuracy_by_day");
        for want in [
            "left hand",
            "right hand",
            "standardized →",
            "held-out accuracy (%)",
        ] {
            assert!(acc.contains(want), "accuracy_by_day.svg lacks {want}");
        }
        let times = svg("task_times");
        for want in [
            "drink-from-cup",
            "teleop (-34 s/day)",
            "align (-50 s/day)",
            "open-door",
        ] {
            assert!(times.contains(want), "task_times.svg lacks {want}");
        }
        let bars = svg("autonomy_comparison");
        for want in ["energy-drink-kitchen", "align+room", "n=2"] {
            assert!(bars.contains(want), "autonomy_comparison.svg lacks {want}");
        }
        let q = svg("questionnaires");
        for want in ["excellent (80.3)", "OK (51)", "TLX median", "align"] {
            assert!(q.contains(want), "questionnaires.svg lacks {want}");
        }
    }

    #[test]
    fn figures_without_data_are_skipped_with_the_reason() {
        let dir = tempfile::tempdir().unwrap();
        let mut rec = records();
        rec.task_trials.clear();
        rec.questionnaires.clear();
        let r = Review::from_records(rec).unwrap();
        let out = write_figures(&r, dir.path()).unwrap();
        assert_eq!(out.files.len(), 2);
        assert_eq!(
            out.skipped,
            vec![
                (FigureKind::TaskTimes, "no completed task trial"),
                (FigureKind::AutonomyComparison, "no completed task trial"),
                (FigureKind::Questionnaires, "no questionnaire"),
            ]
        );
        // an unwritable place is an error naming the path, not a panic
        let file = dir.path().join("a-file");
        std::fs::write(&file, "x").unwrap();
        let e = write_figures(&r, &file.join("sub"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("a-file"), "{e}");
    }
}
