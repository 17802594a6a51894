//! SVG charts (learning curves, success by sector, latency histograms),
//! drawn with plotters' SVG backend. SVG text needs no font library at
//! write time (plotters' bitmap backend would), and the files are small
//! enough to commit beside the model card.

use plotters::coord::Shift;
use plotters::prelude::*;

const SIZE: (u32, u32) = (640, 360);

/// The series colours, in order (matplotlib's "tab10").
const COLORS: [RGBColor; 10] = [
    RGBColor(0x1f, 0x77, 0xb4),
    RGBColor(0xd6, 0x27, 0x28),
    RGBColor(0x2c, 0xa0, 0x2c),
    RGBColor(0xff, 0x7f, 0x0e),
    RGBColor(0x94, 0x67, 0xbd),
    RGBColor(0x8c, 0x56, 0x4b),
    RGBColor(0xe3, 0x77, 0xc2),
    RGBColor(0x7f, 0x7f, 0x7f),
    RGBColor(0xbc, 0xbd, 0x22),
    RGBColor(0x17, 0xbe, 0xcf),
];

fn color(k: usize) -> RGBColor {
    COLORS[k % COLORS.len()]
}

/// The finite points' range on each axis, padded by 5% in y (a flat or
/// empty series still gets a unit range).
fn ranges(series: &[(&str, Vec<(f64, f64)>)]) -> ((f64, f64), (f64, f64)) {
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for &(x, y) in series.iter().flat_map(|(_, p)| p.iter()).filter(|(a, b)| a.is_finite() && b.is_finite()) {
        (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
    }
    let widen = |lo: f64, hi: f64, pad: f64| {
        if lo > hi {
            (0.0, 1.0)
        } else if hi - lo < 1e-12 {
            (lo - 0.5, hi + 0.5)
        } else {
            (lo - pad * (hi - lo), hi + pad * (hi - lo))
        }
    };
    (widen(x0, x1, 0.0), widen(y0, y1, 0.05))
}

fn tick_label(v: &f64) -> String {
    let a = v.abs();
    if a != 0.0 && !(1e-2..1e5).contains(&a) {
        format!("{v:.2e}")
    } else if a >= 100.0 {
        format!("{v:.0}")
    } else {
        format!("{v:.2}")
    }
}

type Drawn = Result<(), Box<dyn std::error::Error>>;
type Svg<'b> = SVGBackend<'b>;

/// Draws onto an SVG string; a drawing error (none is expected from the
/// SVG backend) leaves what was drawn so far.
fn svg(draw: impl FnOnce(&DrawingArea<Svg<'_>, Shift>) -> Drawn) -> String {
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, SIZE).into_drawing_area();
        let _ = root.fill(&WHITE);
        let _ = draw(&root);
        let _ = root.present();
    }
    out
}

/// Every chart's frame: the title, margins and axis label areas.
fn frame<'a, 'b>(root: &'a DrawingArea<Svg<'b>, Shift>, title: &str) -> ChartBuilder<'a, 'b, Svg<'b>> {
    let mut b = ChartBuilder::on(root);
    b.caption(title, ("sans-serif", 16)).margin(10).x_label_area_size(36).y_label_area_size(56);
    b
}

/// One line per series (its finite points), in the series colours, each
/// with its legend entry.
fn draw_lines<X, Y>(
    chart: &mut ChartContext<'_, Svg<'_>, Cartesian2d<X, Y>>,
    series: &[(&str, Vec<(f64, f64)>)],
) -> Drawn
where
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
{
    for (k, (name, points)) in series.iter().enumerate() {
        let c = color(k);
        let finite = points.iter().copied().filter(|(a, b)| a.is_finite() && b.is_finite());
        chart
            .draw_series(LineSeries::new(finite, c.stroke_width(2)))?
            .label(*name)
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], c.stroke_width(2)));
    }
    Ok(())
}

/// The legend box at `position`.
fn draw_legend<'a, 'b: 'a, X: Ranged, Y: Ranged>(
    chart: &mut ChartContext<'a, Svg<'b>, Cartesian2d<X, Y>>,
    position: SeriesLabelPosition,
) -> Drawn {
    chart.configure_series_labels().position(position).background_style(WHITE.mix(0.85)).border_style(BLACK).draw()?;
    Ok(())
}

/// A line chart of `series` (name, points) as SVG text.
pub fn line_chart(title: &str, xlabel: &str, ylabel: &str, series: &[(&str, Vec<(f64, f64)>)]) -> String {
    let ((x0, x1), (y0, y1)) = ranges(series);
    svg(|root| {
        let mut chart = frame(root, title).build_cartesian_2d(x0..x1, y0..y1)?;
        chart
            .configure_mesh()
            .x_desc(xlabel)
            .y_desc(ylabel)
            .x_label_formatter(&tick_label)
            .y_label_formatter(&tick_label)
            .max_light_lines(0)
            .draw()?;
        draw_lines(&mut chart, series)?;
        draw_legend(&mut chart, SeriesLabelPosition::UpperLeft)
    })
}

/// Latency histograms: per series, (latency in us, fraction of samples)
/// points on a logarithmic latency axis (tails span decades).
pub fn latency_histogram(title: &str, series: &[(&str, Vec<(f64, f64)>)]) -> String {
    let positive: Vec<(&str, Vec<(f64, f64)>)> =
        series.iter().map(|(n, p)| (*n, p.iter().copied().filter(|(x, _)| *x > 0.0).collect())).collect();
    let ((x0, x1), (y0, y1)) = ranges(&positive);
    // Whole decades, so the ticks fall on round numbers.
    let (x0, x1) = if x0 > 0.0 {
        let (lo, hi) = (x0.log10().floor(), x1.log10().ceil());
        (10f64.powf(lo), 10f64.powf(hi.max(lo + 1.0)))
    } else {
        (1.0, 10.0)
    };
    svg(|root| {
        let mut chart = frame(root, title).build_cartesian_2d((x0..x1).log_scale(), y0.max(0.0)..y1)?;
        chart
            .configure_mesh()
            .x_desc("latency (us, log scale)")
            .y_desc("fraction of samples")
            .x_label_formatter(&tick_label)
            .y_label_formatter(&tick_label)
            .max_light_lines(0)
            .draw()?;
        draw_lines(&mut chart, &positive)?;
        // The tails are on the right: the legend goes there.
        draw_legend(&mut chart, SeriesLabelPosition::UpperRight)
    })
}

/// Histogram points of `samples_ns` for [`latency_histogram`]: 20 bins per
/// decade, (bin centre in us, fraction of the samples).
pub fn log_bins(samples_ns: &[u64]) -> Vec<(f64, f64)> {
    let n = samples_ns.len().max(1) as f64;
    let mut bins = std::collections::BTreeMap::<i64, u64>::new();
    for &s in samples_ns {
        *bins.entry(((s.max(1) as f64 / 1e3).log10() * 20.0).floor() as i64).or_default() += 1;
    }
    bins.into_iter().map(|(b, c)| (10f64.powf((b as f64 + 0.5) / 20.0), c as f64 / n)).collect()
}

/// A grouped bar chart: one group per category, one bar per series, values
/// in [0, `ymax`].
pub fn bar_chart(title: &str, ylabel: &str, categories: &[String], series: &[(&str, Vec<f64>)], ymax: f64) -> String {
    let groups = categories.len().max(1);
    let bars = series.len().max(1) as f64;
    svg(|root| {
        let mut chart = frame(root, title).build_cartesian_2d(0.0..groups as f64, 0.0..ymax)?;
        chart
            .configure_mesh()
            .y_desc(ylabel)
            .disable_x_mesh()
            .x_labels(groups * 2 + 1)
            .x_label_formatter(&|x| {
                // Each category's label at its group's centre.
                let g = (x - 0.5).round();
                if (x - 0.5 - g).abs() < 1e-6 && g >= 0.0 {
                    categories.get(g as usize).cloned().unwrap_or_default()
                } else {
                    String::new()
                }
            })
            .y_label_formatter(&tick_label)
            .max_light_lines(0)
            .draw()?;
        for (k, (name, values)) in series.iter().enumerate() {
            let c = color(k);
            let width = 0.8 / bars;
            let rects = (0..categories.len()).map(|g| {
                let v = values.get(g).copied().unwrap_or(0.0).clamp(0.0, ymax);
                let x = g as f64 + 0.1 + k as f64 * width;
                Rectangle::new([(x, 0.0), (x + width, v)], c.filled())
            });
            chart
                .draw_series(rects)?
                .label(*name)
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 14, y + 5)], c.filled()));
        }
        draw_legend(&mut chart, SeriesLabelPosition::UpperRight)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn charts_are_svg() {
        let s = line_chart("t", "x", "y", &[("a", vec![(0.0, 1.0), (1.0, 2.0)]), ("b", vec![])]);
        assert!(s.starts_with("<svg") && s.trim_end().ends_with("</svg>"), "{s}");
        assert!(s.contains("<polyline") && s.contains("\na\n</text>"), "{s}");
        let b = bar_chart("s", "rate", &["front".into(), "rear".into()], &[("f32", vec![0.5, 1.0])], 1.0);
        assert!(b.contains("<rect") && b.contains("\nfront\n</text>") && b.contains("\nrear\n</text>"), "{b}");
        let bins = log_bins(&[1000, 1100, 2000, 1_000_000]);
        assert!((bins.iter().map(|p| p.1).sum::<f64>() - 1.0).abs() < 1e-12);
        assert!(bins[0].0 > 0.95 && bins[0].0 < 1.2 && bins[0].1 == 0.5, "{bins:?}");
        assert!((bins.last().unwrap().0 - 1000.0).abs() < 70.0);
        let h = latency_histogram("h", &[("a", bins)]);
        assert!(h.contains("latency (us, log scale)") && h.contains("<polyline"), "{h}");
        // Nothing to draw is still a chart.
        assert!(line_chart("e", "x", "y", &[]).trim_end().ends_with("</svg>"));
    }
}
