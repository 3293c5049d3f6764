//! Drawing at the resolution of the image: plotters places every vertex of a
//! line on a whole pixel, so a straight line given as many points is drawn
//! as a staircase of rounded vertices (wavy), and tick labels are only
//! readable when they do not run into each other. Drawing only: nothing here
//! changes a value that is computed or written.

/// Vertices of a polyline (axis coordinates, inside the box `bx` = (x0, x1,
/// y0, y1) drawn on `dim` pixels) that are needed to draw it within `tol_px`
/// pixels: the Ramer-Douglas-Peucker simplification measured in pixels. A
/// straight run becomes one segment between its two ends (drawn exactly
/// straight); a curve keeps the vertices that shape it. The first and last
/// points are always kept.
pub(super) fn simplify(
    pts: Vec<(f64, f64)>,
    (x0, x1, y0, y1): (f64, f64, f64, f64),
    (w, h): (u32, u32),
    tol_px: f64,
) -> Vec<(f64, f64)> {
    if pts.len() < 3 || !(x1 > x0 && y1 > y0) {
        return pts;
    }
    let sx = w as f64 / (x1 - x0);
    let sy = h as f64 / (y1 - y0);
    let px: Vec<(f64, f64)> = pts.iter().map(|(x, y)| (x * sx, y * sy)).collect();
    let mut keep = vec![false; pts.len()];
    keep[0] = true;
    keep[pts.len() - 1] = true;
    let mut stack = vec![(0, pts.len() - 1)];
    while let Some((a, b)) = stack.pop() {
        if b <= a + 1 {
            continue;
        }
        let (pa, pb) = (px[a], px[b]);
        let (dx, dy) = (pb.0 - pa.0, pb.1 - pa.1);
        let len = dx.hypot(dy);
        let distance = |p: (f64, f64)| {
            if len == 0.0 {
                (p.0 - pa.0).hypot(p.1 - pa.1)
            } else {
                ((p.0 - pa.0) * dy - (p.1 - pa.1) * dx).abs() / len
            }
        };
        let (far, d) = (a + 1..b)
            .map(|i| (i, distance(px[i])))
            .fold((a, -1.0), |m, c| if c.1 > m.1 { c } else { m });
        if d > tol_px {
            keep[far] = true;
            stack.push((a, far));
            stack.push((far, b));
        }
    }
    pts.into_iter()
        .zip(keep)
        .filter_map(|(p, k)| k.then_some(p))
        .collect()
}

/// Width of a tick label in pixels at the tick font (DejaVu Sans at 13 px:
/// digits are 0.636 em wide, the widest glyph a label holds; rounded up).
fn label_px(label: &str) -> f64 {
    8.5 * label.chars().count() as f64
}

/// Most labels, at most `wanted`, that fit side by side on an axis of
/// `axis_px` pixels from `lo` to `hi`: `labels(n)` gives the key points and
/// labels that asking for `n` ticks makes; each pair of neighbours must be
/// at least half their widths plus a 12 px gap apart. At least 2.
pub(super) fn fitting_ticks(
    wanted: usize,
    axis_px: u32,
    (lo, hi): (f64, f64),
    labels: &dyn Fn(usize) -> Vec<(f64, String)>,
) -> usize {
    let to_px = |v: f64| (v - lo) / (hi - lo) * axis_px as f64;
    (2..=wanted.max(2))
        .rev()
        .find(|&n| {
            labels(n).windows(2).all(|pair| {
                let gap = to_px(pair[1].0) - to_px(pair[0].0);
                gap.abs() >= (label_px(&pair[0].1) + label_px(&pair[1].1)) / 2.0 + 12.0
            })
        })
        .unwrap_or(2)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_straight_line_is_drawn_as_its_two_ends() {
        let pts: Vec<(f64, f64)> = (0..=50)
            .map(|i| (i as f64 / 50.0, 3.0 + 2.0 * i as f64 / 50.0))
            .collect();
        let kept = simplify(pts.clone(), (0.0, 1.0, 0.0, 6.0), (800, 300), 0.25);
        assert_eq!(kept, vec![pts[0], pts[50]]);
    }

    #[test]
    fn a_curve_keeps_its_shape_within_the_tolerance() {
        let pts: Vec<(f64, f64)> = (0..=400)
            .map(|i| {
                let x = i as f64 / 400.0;
                (x, (6.0 * x).sin())
            })
            .collect();
        let (bx, dim, tol) = ((0.0, 1.0, -1.0, 1.0), (600, 300), 0.25);
        let kept = simplify(pts.clone(), bx, dim, tol);
        assert!(kept.len() < pts.len() && kept.len() > 10, "{}", kept.len());
        // Every point lies within the tolerance (in pixels) of the line
        // through the drawn segment over it, the property the drawing needs.
        let (sx, sy) = (600.0, 150.0);
        for p in &pts {
            let s = kept
                .windows(2)
                .find(|s| s[0].0 <= p.0 && p.0 <= s[1].0)
                .expect("covered");
            let (ax, ay) = (s[0].0 * sx, s[0].1 * sy);
            let (dx, dy) = (s[1].0 * sx - ax, s[1].1 * sy - ay);
            let d = ((p.0 * sx - ax) * dy - (p.1 * sy - ay) * dx).abs() / dx.hypot(dy);
            assert!(d <= tol + 1e-9, "{p:?}: {d} px");
        }
    }

    #[test]
    fn tick_labels_do_not_collide() {
        // Seven-character labels (59.5 px, so centres 71.5 px apart at
        // least) on a 140 px axis: three would stand 70 px apart, two fit.
        let labels = |n: usize| -> Vec<(f64, String)> {
            let step = 0.0004 / (n - 1) as f64;
            (0..n)
                .map(|i| {
                    let v = 0.0100 + step * i as f64;
                    (v, format!("{v:.5}"))
                })
                .collect()
        };
        assert_eq!(fitting_ticks(4, 140, (0.0100, 0.0104), &labels), 2);
        assert_eq!(fitting_ticks(4, 144, (0.0100, 0.0104), &labels), 3);
        // A wide axis keeps what was asked for.
        assert_eq!(fitting_ticks(4, 1000, (0.0100, 0.0104), &labels), 4);
    }
}
