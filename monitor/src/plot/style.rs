//! Shared look: embedded font, colours, chart frame, side legend.

use std::error::Error;
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::FontStyle;

/// DejaVu Sans, embedded so text renders without system fonts.
pub(crate) static FONT: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");

/// Default figure size in pixels.
pub(crate) const SIZE: (u32, u32) = (1200, 800);
/// Width of the legend column on the right of a figure.
pub(crate) const LEGEND_W: u32 = 230;

/// A backend whose errors can be boxed.
pub(crate) trait Backend: DrawingBackend<ErrorType: 'static> {}
impl<DB: DrawingBackend<ErrorType: 'static>> Backend for DB {}

pub(crate) type Area<DB> = DrawingArea<DB, Shift>;
pub(crate) type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;
pub(crate) type Res<T> = Result<T, Box<dyn Error>>;

/// Registers the embedded font as "sans-serif" (once per process).
pub(crate) fn register_font() -> Result<(), String> {
    static DONE: OnceLock<Result<(), String>> = OnceLock::new();
    DONE.get_or_init(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, FONT)
            .map_err(|_| "embedded font DejaVuSans.ttf is invalid".to_string())
    })
    .clone()
}

/// Text style of the given pixel size.
pub(crate) fn font(size: u32) -> TextStyle<'static> {
    ("sans-serif", size).into_font().color(&BLACK)
}

/// A distinct colour per agent (Tableau 10, then hues around the circle).
pub(crate) fn agent_color(i: usize) -> RGBColor {
    const TAB10: [(u8, u8, u8); 10] = [
        (31, 119, 180),
        (255, 127, 14),
        (44, 160, 44),
        (214, 39, 40),
        (148, 103, 189),
        (140, 86, 75),
        (227, 119, 194),
        (127, 127, 127),
        (188, 189, 34),
        (23, 190, 207),
    ];
    match TAB10.get(i) {
        Some(&(r, g, b)) => RGBColor(r, g, b),
        None => {
            let HSLColor(h, s, l) = HSLColor((i as f64 * 0.618_034).fract(), 0.65, 0.45);
            let c = HSLColor(h, s, l).to_backend_color().rgb;
            RGBColor(c.0, c.1, c.2)
        }
    }
}

/// Fills `root` white and splits it into (plot area, legend column).
pub(crate) fn with_legend<DB: Backend>(root: &Area<DB>) -> Res<(Area<DB>, Area<DB>)> {
    root.fill(&WHITE)?;
    let (w, _) = root.dim_in_pixel();
    Ok(root.split_horizontally(w.saturating_sub(LEGEND_W)))
}

/// A Cartesian chart with caption, labelled axes and a light grid.
pub(crate) fn chart<'a, DB: Backend>(
    area: &'a Area<DB>,
    title: &str,
    x: (f64, f64),
    y: (f64, f64),
    x_desc: &str,
    y_desc: &str,
) -> Res<Chart<'a, DB>> {
    let mut chart = ChartBuilder::on(area)
        .caption(title, font(26))
        .margin(18)
        .x_label_area_size(55)
        .y_label_area_size(85)
        .build_cartesian_2d(x.0..x.1, y.0..y.1)?;
    mesh(&mut chart, x_desc, y_desc)?;
    Ok(chart)
}

/// Draws the axes with labels, compact tick text and a light grid.
pub(crate) fn mesh<DB: Backend>(chart: &mut Chart<'_, DB>, x_desc: &str, y_desc: &str) -> Res<()> {
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .x_label_formatter(&|v| tick_label(*v))
        .y_label_formatter(&|v| tick_label(*v))
        .label_style(font(17))
        .axis_desc_style(font(20))
        .bold_line_style(RGBColor(215, 215, 215))
        .light_line_style(RGBColor(240, 240, 240))
        .draw()?;
    Ok(())
}

/// Compact axis tick text: at most 3 decimals, scientific for huge/tiny values.
pub(crate) fn tick_label(v: f64) -> String {
    let a = v.abs();
    if a < 1e-12 {
        "0".into()
    } else if !(1e-3..1e5).contains(&a) {
        format!("{v:.1e}")
    } else {
        let s = format!("{v:.3}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    }
}

/// Draws curve segments, clamping y into the chart's range.
pub(crate) fn draw_curve<DB: Backend>(
    chart: &mut Chart<'_, DB>,
    segments: &[Vec<(f64, f64)>],
    style: ShapeStyle,
) -> Res<()> {
    let y = chart.y_range();
    for seg in segments {
        let pts: Vec<_> = seg.iter().map(|&(t, v)| (t, v.clamp(y.start, y.end))).collect();
        polyline(chart, &pts, style)?;
    }
    Ok(())
}

/// Draws a polyline. Lines wider than 1 px are drawn as separate pixel-distinct
/// segments: plotters' mitred joins blow up at spikes and repeated points.
pub(crate) fn polyline<DB: Backend>(chart: &mut Chart<'_, DB>, pts: &[(f64, f64)], style: ShapeStyle) -> Res<()> {
    if style.stroke_width <= 1 {
        chart.draw_series(LineSeries::new(pts.iter().copied(), style))?;
        return Ok(());
    }
    let mut kept: Vec<(f64, f64)> = Vec::with_capacity(pts.len());
    let mut last = None;
    for &p in pts {
        let px = chart.backend_coord(&p);
        if last != Some(px) {
            kept.push(p);
            last = Some(px);
        }
    }
    chart.draw_series(kept.windows(2).map(|w| PathElement::new(vec![w[0], w[1]], style)))?;
    Ok(())
}

/// Dashed horizontal line at `y` across the chart.
pub(crate) fn hline<DB: Backend>(chart: &mut Chart<'_, DB>, y: f64, style: ShapeStyle) -> Res<()> {
    let x = chart.x_range();
    chart.draw_series(DashedLineSeries::new([(x.start, y), (x.end, y)], 12, 7, style))?;
    Ok(())
}

/// How a legend entry is marked.
#[derive(Clone, Copy)]
pub(crate) enum Mark {
    Line,
    Dashed,
    Dot,
}

/// One row of a side legend.
pub(crate) struct Entry {
    pub label: String,
    pub color: RGBAColor,
    pub mark: Mark,
}

impl Entry {
    pub fn new(label: impl Into<String>, color: impl Color, mark: Mark) -> Self {
        Entry { label: label.into(), color: color.to_rgba(), mark }
    }
}

/// Draws `entries` as a column in `area` (rows beyond the height are elided).
pub(crate) fn side_legend<DB: Backend>(area: &Area<DB>, entries: &[Entry]) -> Res<()> {
    let (_, h) = area.dim_in_pixel();
    let row = 28;
    let max_rows = ((h as i32 - 80) / row).max(1) as usize;
    for (k, e) in entries.iter().enumerate() {
        let y = 70 + row * k as i32;
        if k + 1 == max_rows && entries.len() > max_rows {
            area.draw(&Text::new(format!("… {} more", entries.len() - k), (10, y - 9), font(17)))?;
            break;
        }
        let style = e.color.stroke_width(3);
        match e.mark {
            Mark::Line => area.draw(&PathElement::new(vec![(8, y), (42, y)], style))?,
            Mark::Dashed => {
                area.draw(&plotters::element::DashedPathElement::new(vec![(8, y), (42, y)], 8, 5, style))?
            }
            Mark::Dot => area.draw(&Circle::new((25, y), 6, e.color.filled()))?,
        }
        area.draw(&Text::new(e.label.clone(), (50, y - 9), font(17)))?;
    }
    Ok(())
}
