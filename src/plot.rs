//! Minimal SVG charts (learning curves, success by sector, latency
//! histograms). SVG text needs no font library at write time, unlike
//! plotters' bitmap backend, and the files are small enough to commit.

use std::fmt::Write;

const W: f64 = 640.0;
const H: f64 = 360.0;
const L: f64 = 70.0;
const R: f64 = 20.0;
const T: f64 = 40.0;
const B: f64 = 50.0;
const COLORS: [&str; 10] =
    ["#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"];

fn nice_range(lo: f64, hi: f64) -> (f64, f64) {
    if !(lo.is_finite() && hi.is_finite()) {
        return (0.0, 1.0);
    }
    if (hi - lo).abs() < 1e-12 {
        return (lo - 0.5, hi + 0.5);
    }
    let pad = 0.05 * (hi - lo);
    (lo - pad, hi + pad)
}

fn header(svg: &mut String, title: &str, xlabel: &str, ylabel: &str) {
    let _ = write!(
        svg,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" viewBox="0 0 {W} {H}" font-family="sans-serif" font-size="12">
<rect width="100%" height="100%" fill="white"/>
<text x="{}" y="22" text-anchor="middle" font-size="15">{}</text>
<text x="{}" y="{}" text-anchor="middle">{}</text>
<text x="16" y="{}" text-anchor="middle" transform="rotate(-90 16 {})">{}</text>
<rect x="{L}" y="{T}" width="{}" height="{}" fill="none" stroke="black"/>
"#,
        W / 2.0,
        esc(title),
        L + (W - L - R) / 2.0,
        H - 12.0,
        esc(xlabel),
        T + (H - T - B) / 2.0,
        T + (H - T - B) / 2.0,
        esc(ylabel),
        W - L - R,
        H - T - B
    );
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

fn ticks(svg: &mut String, x: (f64, f64), y: (f64, f64), xticks: bool, log_x: bool) {
    for k in 0..=4 {
        let f = k as f64 / 4.0;
        let yv = y.0 + f * (y.1 - y.0);
        let py = H - B - f * (H - T - B);
        let _ = writeln!(svg, r##"<line x1="{L}" y1="{py:.1}" x2="{}" y2="{py:.1}" stroke="#ddd"/>"##, W - R);
        let _ = writeln!(svg, r#"<text x="{}" y="{:.1}" text-anchor="end">{}</text>"#, L - 4.0, py + 4.0, fmt_num(yv));
        if xticks {
            let xv = x.0 + f * (x.1 - x.0);
            let px = L + f * (W - L - R);
            let _ = writeln!(
                svg,
                r#"<text x="{px:.1}" y="{}" text-anchor="middle">{}</text>"#,
                H - B + 16.0,
                fmt_num(if log_x { 10f64.powf(xv) } else { xv })
            );
        }
    }
}

fn fmt_num(v: f64) -> String {
    let a = v.abs();
    if a != 0.0 && !(1e-2..1e5).contains(&a) {
        format!("{v:.2e}")
    } else if a >= 100.0 {
        format!("{v:.0}")
    } else {
        format!("{v:.2}")
    }
}

/// A line chart of `series` (name, points) written as SVG text.
pub fn line_chart(title: &str, xlabel: &str, ylabel: &str, series: &[(&str, Vec<(f64, f64)>)]) -> String {
    chart(title, xlabel, ylabel, series, false)
}

/// Latency histograms: per series, (latency in us, fraction of samples)
/// points on a logarithmic latency axis (tails span decades).
pub fn latency_histogram(title: &str, series: &[(&str, Vec<(f64, f64)>)]) -> String {
    let logged: Vec<(&str, Vec<(f64, f64)>)> = series
        .iter()
        .map(|(n, p)| (*n, p.iter().filter(|(x, _)| *x > 0.0).map(|&(x, y)| (x.log10(), y)).collect()))
        .collect();
    chart(title, "latency (us, log scale)", "fraction of samples", &logged, true)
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

fn chart(title: &str, xlabel: &str, ylabel: &str, series: &[(&str, Vec<(f64, f64)>)], log_x: bool) -> String {
    let pts = series.iter().flat_map(|(_, p)| p.iter()).filter(|(a, b)| a.is_finite() && b.is_finite());
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for &(x, y) in pts {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    let (x0, x1) = if x0 > x1 {
        (0.0, 1.0)
    } else if log_x {
        // Whole decades, so the ticks fall on round numbers.
        (x0.floor(), x1.ceil().max(x0.floor() + 1.0))
    } else if x0 == x1 {
        (x0 - 0.5, x1 + 0.5)
    } else {
        (x0, x1)
    };
    let (y0, y1) = if y0 > y1 { (0.0, 1.0) } else { nice_range(y0, y1) };
    let mut svg = String::new();
    header(&mut svg, title, xlabel, ylabel);
    ticks(&mut svg, (x0, x1), (y0, y1), true, log_x);
    let px = |x: f64| L + (x - x0) / (x1 - x0) * (W - L - R);
    let py = |y: f64| H - B - (y - y0) / (y1 - y0) * (H - T - B);
    for (k, (name, p)) in series.iter().enumerate() {
        let c = COLORS[k % COLORS.len()];
        let mut d = String::new();
        for &(x, y) in p.iter().filter(|(a, b)| a.is_finite() && b.is_finite()) {
            let _ = write!(d, "{}{:.1},{:.1}", if d.is_empty() { "M" } else { " L" }, px(x), py(y));
        }
        let _ = writeln!(svg, r#"<path d="{d}" fill="none" stroke="{c}" stroke-width="1.5"/>"#);
        let ly = T + 14.0 + 16.0 * k as f64;
        // Latency histograms keep their tails on the right: legend there.
        let lx = if log_x { W - R - 230.0 } else { L + 10.0 };
        let _ = writeln!(
            svg,
            r#"<line x1="{}" y1="{ly}" x2="{}" y2="{ly}" stroke="{c}" stroke-width="2"/><text x="{}" y="{}">{}</text>"#,
            lx,
            lx + 20.0,
            lx + 25.0,
            ly + 4.0,
            esc(name)
        );
    }
    svg.push_str("</svg>\n");
    svg
}

/// A grouped bar chart: one group per category, one bar per series, values
/// in [0, `ymax`].
pub fn bar_chart(title: &str, ylabel: &str, categories: &[String], series: &[(&str, Vec<f64>)], ymax: f64) -> String {
    let mut svg = String::new();
    header(&mut svg, title, "", ylabel);
    ticks(&mut svg, (0.0, 1.0), (0.0, ymax), false, false);
    let n = categories.len().max(1) as f64;
    let gw = (W - L - R) / n;
    let bw = 0.8 * gw / series.len().max(1) as f64;
    for (g, cat) in categories.iter().enumerate() {
        let gx = L + g as f64 * gw;
        let _ = writeln!(
            svg,
            r#"<text x="{:.1}" y="{}" text-anchor="middle">{}</text>"#,
            gx + gw / 2.0,
            H - B + 16.0,
            esc(cat)
        );
        for (k, (_, v)) in series.iter().enumerate() {
            let val = v.get(g).copied().unwrap_or(0.0).clamp(0.0, ymax);
            let h = val / ymax * (H - T - B);
            let _ = writeln!(
                svg,
                r#"<rect x="{:.1}" y="{:.1}" width="{bw:.1}" height="{h:.1}" fill="{}"/>"#,
                gx + 0.1 * gw + k as f64 * bw,
                H - B - h,
                COLORS[k % COLORS.len()]
            );
        }
    }
    for (k, (name, _)) in series.iter().enumerate() {
        let ly = T + 14.0 + 16.0 * k as f64;
        let _ = writeln!(
            svg,
            r#"<rect x="{}" y="{}" width="14" height="10" fill="{}"/><text x="{}" y="{}">{}</text>"#,
            W - R - 120.0,
            ly - 8.0,
            COLORS[k % COLORS.len()],
            W - R - 100.0,
            ly + 2.0,
            esc(name)
        );
    }
    svg.push_str("</svg>\n");
    svg
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn charts_are_svg() {
        let s = line_chart("t", "x", "y", &[("a", vec![(0.0, 1.0), (1.0, 2.0)]), ("b", vec![])]);
        assert!(s.starts_with("<svg") && s.trim_end().ends_with("</svg>"));
        assert!(s.contains("M70.0,"));
        let b = bar_chart("s", "rate", &["front".into(), "rear".into()], &[("f32", vec![0.5, 1.0])], 1.0);
        assert!(b.contains("<rect") && b.contains("front"));
        let bins = log_bins(&[1000, 1100, 2000, 1_000_000]);
        assert!((bins.iter().map(|p| p.1).sum::<f64>() - 1.0).abs() < 1e-12);
        assert!(bins[0].0 > 0.95 && bins[0].0 < 1.2 && bins[0].1 == 0.5, "{bins:?}");
        assert!((bins.last().unwrap().0 - 1000.0).abs() < 70.0);
        let h = latency_histogram("h", &[("a", bins)]);
        assert!(h.contains("latency (us, log scale)") && h.contains("<path"));
    }
}
