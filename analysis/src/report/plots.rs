//! The report's plots, as SVG text (plotters' SVG backend; no fonts or bitmaps, so the bytes
//! depend only on the data).
//!
//! Long series are thinned to at most [`MAX_POINTS`] points by keeping, per bucket, the
//! samples with the smallest and largest value, so the envelope of the error is kept.

use crate::events::EventSpan;
use plotters::prelude::*;

/// Most points drawn per series.
pub const MAX_POINTS: usize = 2000;

/// A named series of `(x, y)` points.
pub struct Series {
    pub name: String,
    pub points: Vec<(f64, f64)>,
    pub color: RGBColor,
    /// Drawn as dots instead of a line.
    pub dots: bool,
}

/// The colours of successive series.
pub const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];

/// A series from `x` and `y`, thinned (min and max per bucket, in x order).
pub fn series(name: &str, x: &[f64], y: &[f64], color: RGBColor, dots: bool) -> Series {
    let n = x.len().min(y.len());
    let mut pts = Vec::new();
    if n <= MAX_POINTS {
        pts.extend((0..n).map(|i| (x[i], y[i])));
    } else {
        let buckets = MAX_POINTS / 2;
        for b in 0..buckets {
            let lo = b * n / buckets;
            let hi = ((b + 1) * n / buckets).max(lo + 1).min(n);
            let (mut imin, mut imax) = (lo, lo);
            for i in lo..hi {
                if y[i] < y[imin] {
                    imin = i;
                }
                if y[i] > y[imax] {
                    imax = i;
                }
            }
            let (a, c) = if imin <= imax {
                (imin, imax)
            } else {
                (imax, imin)
            };
            pts.push((x[a], y[a]));
            if c != a {
                pts.push((x[c], y[c]));
            }
        }
    }
    pts.retain(|p| p.0.is_finite() && p.1.is_finite());
    Series {
        name: name.to_string(),
        points: pts,
        color,
        dots,
    }
}

fn range(series: &[Series], axis: usize) -> (f64, f64) {
    let vals = series.iter().flat_map(|s| {
        s.points
            .iter()
            .map(move |p| if axis == 0 { p.0 } else { p.1 })
    });
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in vals {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() || !hi.is_finite() {
        return (0.0, 1.0);
    }
    let span = hi - lo;
    let pad = if span > 0.0 {
        0.05 * span
    } else {
        lo.abs().max(1.0) * 0.05
    };
    (lo - pad, hi + pad)
}

/// Fill colours of the event spans (drawn at [`SPAN_OPACITY`]), by event index.
pub const SPAN_COLORS: [RGBColor; 4] = [
    RGBColor(255, 160, 0),
    RGBColor(0, 150, 200),
    RGBColor(160, 80, 200),
    RGBColor(90, 170, 60),
];
/// Opacity of an event span's shading.
pub const SPAN_OPACITY: f64 = 0.18;

/// An x-y chart of `series`; `equal_axes` gives both axes the same scale (maps).
pub fn chart(
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    equal_axes: bool,
) -> String {
    draw(title, x_label, y_label, series, equal_axes, &[])
}

/// A chart of `series` against time (s) with the field events shaded as labelled spans
/// (clipped to the plotted time range).
pub fn time_chart(title: &str, y_label: &str, series: &[Series], spans: &[EventSpan]) -> String {
    draw(title, "t (s)", y_label, series, false, spans)
}

fn draw(
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    equal_axes: bool,
    spans: &[EventSpan],
) -> String {
    let (w, h) = (760u32, if equal_axes { 560u32 } else { 300u32 });
    let (mut x0, mut x1) = range(series, 0);
    let (mut y0, mut y1) = range(series, 1);
    if equal_axes {
        // Same metres per pixel on both axes (plot area ≈ (w − 70) × (h − 70)).
        let (pw, ph) = ((w - 70) as f64, (h - 70) as f64);
        let scale = ((x1 - x0) / pw).max((y1 - y0) / ph);
        let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
        x0 = cx - 0.5 * scale * pw;
        x1 = cx + 0.5 * scale * pw;
        y0 = cy - 0.5 * scale * ph;
        y1 = cy + 0.5 * scale * ph;
    }
    let mut svg = String::new();
    let drawn = (|| -> Result<(), Box<dyn std::error::Error + '_>> {
        let root = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
        root.fill(&WHITE)?;
        let mut ch = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 16))
            .margin(8)
            .x_label_area_size(34)
            .y_label_area_size(60)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        ch.configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .light_line_style(RGBColor(235, 235, 235))
            .draw()?;
        for sp in spans {
            let (a, b) = (sp.start_s.max(x0), sp.end_s.min(x1));
            if !(b > a) {
                continue;
            }
            let color = SPAN_COLORS[sp.index % SPAN_COLORS.len()];
            ch.draw_series(std::iter::once(Rectangle::new(
                [(a, y0), (b, y1)],
                color.mix(SPAN_OPACITY).filled(),
            )))?;
            ch.draw_series(std::iter::once(Text::new(
                sp.label.clone(),
                (a, y1),
                ("sans-serif", 11).into_font().color(&color),
            )))?;
        }
        for s in series {
            let color = s.color;
            if s.dots {
                ch.draw_series(s.points.iter().map(|&p| Circle::new(p, 2, color.filled())))?
                    .label(s.name.as_str())
                    .legend(move |(x, y)| Circle::new((x + 10, y), 3, color.filled()));
            } else {
                ch.draw_series(LineSeries::new(s.points.iter().copied(), &color))?
                    .label(s.name.as_str())
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
            }
        }
        ch.configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()?;
        root.present()?;
        Ok(())
    })();
    match drawn {
        Ok(()) => svg,
        Err(e) => format!("<p>plot {title} could not be drawn: {e}</p>"),
    }
}

/// Histogram of `x` (bars as a step line of density, per `x_unit`) with the fitted `density`
/// overlaid.
pub fn histogram(
    title: &str,
    x_label: &str,
    x_unit: &str,
    x: &[f64],
    density: Option<&dyn Fn(f64) -> f64>,
) -> String {
    let finite: Vec<f64> = x.iter().copied().filter(|v| v.is_finite()).collect();
    if finite.len() < 2 {
        return format!("<p>{title}: too few samples for a histogram</p>");
    }
    let lo = finite.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = finite.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let bins = 50usize;
    let width = if hi > lo {
        (hi - lo) / bins as f64
    } else {
        1e-3
    };
    let mut counts = vec![0usize; bins];
    for v in &finite {
        let b = (((v - lo) / width) as usize).min(bins - 1);
        counts[b] += 1;
    }
    let n = finite.len() as f64;
    let mut step = Vec::with_capacity(2 * bins + 2);
    step.push((lo, 0.0));
    for (b, c) in counts.iter().enumerate() {
        let d = *c as f64 / (n * width);
        step.push((lo + b as f64 * width, d));
        step.push((lo + (b + 1) as f64 * width, d));
    }
    step.push((lo + bins as f64 * width, 0.0));
    let mut s = vec![Series {
        name: "samples (density)".into(),
        points: step,
        color: PALETTE[0],
        dots: false,
    }];
    if let Some(f) = density {
        let pts = (0..=200)
            .map(|i| {
                let v = lo + (hi - lo) * i as f64 / 200.0;
                (v, f(v))
            })
            .filter(|p| p.1.is_finite())
            .collect();
        s.push(Series {
            name: "fitted density".into(),
            points: pts,
            color: PALETTE[1],
            dots: false,
        });
    }
    chart(title, x_label, &format!("density (1/{x_unit})"), &s, false)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The `x` and `width` of the `<rect>` filled with `color`.
    fn rect_of(svg: &str, color: RGBColor) -> (f64, f64) {
        let fill = format!("fill=\"#{:02X}{:02X}{:02X}\"", color.0, color.1, color.2);
        let tag = svg
            .split("<rect")
            .find(|t| t.split('>').next().is_some_and(|a| a.contains(&fill)))
            .unwrap_or_else(|| panic!("no rect with {fill} in {svg}"));
        let attr = |name: &str| -> f64 {
            let at = tag.find(&format!(" {name}=\"")).unwrap() + name.len() + 3;
            tag[at..].split('"').next().unwrap().parse().unwrap()
        };
        (attr("x"), attr("width"))
    }

    #[test]
    fn an_event_span_is_shaded_over_its_time_range() {
        // Data over t in [0, 100] s: the x axis spans [−5, 105] (5 % padding). A span wider
        // than the axis is clipped to the plot area (left edge L, width W), so the 30–50 s
        // span must start at L + 35/110·W and be 20/110·W wide (±1 px of rounding).
        let t: Vec<f64> = (0..=100).map(|i| i as f64).collect();
        let y: Vec<f64> = t.iter().map(|v| (v * 0.1).sin()).collect();
        let span = |index: usize, a: f64, b: f64| EventSpan {
            index,
            label: format!("span {index}"),
            start_s: a,
            end_s: b,
        };
        let svg = time_chart(
            "test",
            "m",
            &[series("y", &t, &y, PALETTE[0], false)],
            &[span(0, 30.0, 50.0), span(1, -1e3, 1e3)],
        );
        let (x, w) = rect_of(&svg, SPAN_COLORS[0]);
        let (left, width) = rect_of(&svg, SPAN_COLORS[1]);
        assert!(width > 600.0, "plot area {width} px of a 760 px chart");
        assert!(
            (x - (left + 35.0 / 110.0 * width)).abs() <= 1.0,
            "x {x}, area {left} + {width}"
        );
        assert!((w - 20.0 / 110.0 * width).abs() <= 1.0, "width {w}");
        let text: String = svg
            .split("<text")
            .filter(|t| t.contains("span 0"))
            .collect();
        assert!(!text.is_empty(), "the label is drawn: {svg}");
        // A span outside the plotted range draws nothing.
        let none = time_chart(
            "t",
            "m",
            &[series("y", &t, &y, PALETTE[0], false)],
            &[span(2, 200.0, 300.0)],
        );
        assert!(!none.contains(&format!("#{:02X}", SPAN_COLORS[2].0)));
    }
}
