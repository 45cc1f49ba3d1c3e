//! Does the open-loop ranking predict the closed-loop one? Spearman's rank correlation between
//! an open-loop measure of the trained models (`sim proposals`) and their closed-loop score
//! (`sim run --closed-loop`), and the scatter as an SVG figure (the sim's one plotting code).

use crate::engine::plot::xy::{XyPanel, XySeries, xy_chart_svg};

/// Average ranks (1-based) of `x`, ties sharing the mean of their ranks.
fn ranks(x: &[f64]) -> Vec<f64> {
    let mut order: Vec<usize> = (0..x.len()).collect();
    order.sort_by(|&a, &b| x[a].total_cmp(&x[b]));
    let mut r = vec![0.0; x.len()];
    let mut i = 0;
    while i < order.len() {
        let mut j = i;
        while j + 1 < order.len() && x[order[j + 1]] == x[order[i]] {
            j += 1;
        }
        let mean = (i + j) as f64 / 2.0 + 1.0;
        for &k in &order[i..=j] {
            r[k] = mean;
        }
        i = j + 1;
    }
    r
}

/// Spearman's rank correlation of `x` and `y` (Pearson's on average ranks, as
/// `scipy.stats.spearmanr`); `None` for fewer than 3 pairs or a constant side.
pub fn spearman(x: &[f64], y: &[f64]) -> Option<f64> {
    if x.len() != y.len() || x.len() < 3 {
        return None;
    }
    let (rx, ry) = (ranks(x), ranks(y));
    let n = x.len() as f64;
    let (mx, my) = (rx.iter().sum::<f64>() / n, ry.iter().sum::<f64>() / n);
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (a, b) in rx.iter().zip(&ry) {
        sxy += (a - mx) * (b - my);
        sxx += (a - mx) * (a - mx);
        syy += (b - my) * (b - my);
    }
    (sxx > 0.0 && syy > 0.0).then(|| sxy / (sxx * syy).sqrt())
}

/// One model's point: its name, open-loop measure and closed-loop score.
pub struct ScatterPoint {
    /// Legend text (the model's name).
    pub label: String,
    /// The open-loop measure (x).
    pub open: f64,
    /// The closed-loop score (y).
    pub closed: f64,
}

/// The scatter of `points` as an SVG figure: each model a plus-shaped marker (the plot code
/// draws lines; a marker is two short strokes through the point), `x_label` on the x axis,
/// the rank correlation in the title.
pub fn scatter_svg(title: &str, x_label: &str, points: &[ScatterPoint]) -> String {
    let span = |v: Vec<f64>| {
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let pad = ((hi - lo) * 0.1).max(1e-3);
        (lo - pad, hi + pad)
    };
    let x_range = span(points.iter().map(|p| p.open).collect());
    let y_range = span(points.iter().map(|p| p.closed).collect());
    let (dx, dy) = (
        (x_range.1 - x_range.0) * 0.015,
        (y_range.1 - y_range.0) * 0.02,
    );
    let rho = spearman(
        &points.iter().map(|p| p.open).collect::<Vec<_>>(),
        &points.iter().map(|p| p.closed).collect::<Vec<_>>(),
    );
    let series = points
        .iter()
        .map(|p| XySeries {
            label: p.label.clone(),
            points: vec![
                (p.open - dx, p.closed),
                (p.open + dx, p.closed),
                (p.open, p.closed),
                (p.open, p.closed - dy),
                (p.open, p.closed + dy),
            ],
            dashed: false,
        })
        .collect();
    let panel = XyPanel {
        title: match rho {
            Some(r) => format!("{title} (Spearman {r:+.3}, {} models)", points.len()),
            None => format!("{title} ({} models)", points.len()),
        },
        x_label: x_label.into(),
        y_label: "closed-loop score".into(),
        x_range,
        y_range,
        diagonal: false,
        series,
    };
    xy_chart_svg(title, &[panel])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spearman_matches_scipy_on_ties() {
        // scipy.stats.spearmanr([1, 2, 2, 4, 5], [2, 1, 4, 3, 5]).statistic = 0.6668859288553503
        // (ranks x: 1, 2.5, 2.5, 4, 5).
        let r = spearman(&[1.0, 2.0, 2.0, 4.0, 5.0], &[2.0, 1.0, 4.0, 3.0, 5.0]).unwrap();
        assert!((r - 0.666_885_928_855_350_3).abs() < 1e-12, "{r}");
        assert_eq!(spearman(&[1.0, 2.0, 3.0], &[3.0, 2.0, 1.0]), Some(-1.0));
        assert_eq!(spearman(&[1.0, 1.0, 1.0], &[3.0, 2.0, 1.0]), None);
    }
}
