//! The picture of an understood video: the three class probabilities over time as curves,
//! the classifier's segments as a band beneath, and the truth's band under that when known.

use hrc_core::assembly::Action;
use std::fmt::Write;

/// Colours of the classes (screw, insert, other): distinct for colour-blind readers.
const COLOURS: [&str; 3] = ["#d55e00", "#0072b2", "#999999"];

/// An SVG of `p` (one probability triple per frame at `fps`), the predicted classes, and
/// the truth when given (one class per frame).
#[must_use]
pub fn probability_plot(
    p: &[[f32; 3]],
    predicted: &[Action],
    truth: Option<&[Action]>,
    fps: f32,
    title: &str,
) -> String {
    let (w, plot_h, band_h, left, top) = (960.0f32, 240.0f32, 18.0f32, 56.0f32, 36.0f32);
    let bands = 1 + usize::from(truth.is_some());
    let h = top + plot_h + 30.0 + bands as f32 * (band_h + 8.0) + 40.0;
    let n = p.len().max(1);
    let x_of = |i: usize| left + (w - left - 16.0) * i as f32 / n as f32;
    let y_of = |v: f32| top + plot_h * (1.0 - v.clamp(0.0, 1.0));
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="sans-serif" font-size="12">"#
    );
    let _ = writeln!(s, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let _ = writeln!(
        s,
        r#"<text x="{left}" y="20" font-size="14">{}</text>"#,
        escape(title)
    );
    // Axes and grid.
    for k in 0..=4 {
        let v = k as f32 / 4.0;
        let y = y_of(v);
        let _ = writeln!(
            s,
            r##"<line x1="{left}" y1="{y}" x2="{}" y2="{y}" stroke="#ddd"/><text x="{}" y="{}" text-anchor="end">{v:.2}</text>"##,
            w - 16.0,
            left - 6.0,
            y + 4.0
        );
    }
    let seconds = n as f32 / fps.max(1.0);
    let step = [1.0f32, 2.0, 5.0, 10.0, 30.0, 60.0]
        .into_iter()
        .find(|st| seconds / st <= 12.0)
        .unwrap_or(120.0);
    let mut t = 0.0;
    while t <= seconds {
        let x = x_of((t * fps) as usize);
        let _ = writeln!(
            s,
            r##"<line x1="{x}" y1="{top}" x2="{x}" y2="{}" stroke="#eee"/><text x="{x}" y="{}" text-anchor="middle">{t:.0} s</text>"##,
            top + plot_h,
            top + plot_h + 16.0
        );
        t += step;
    }
    // Curves.
    for (k, class) in Action::ALL.iter().enumerate() {
        let mut d = String::new();
        for (i, v) in p.iter().enumerate() {
            let _ = write!(
                d,
                "{}{:.1},{:.1}",
                if i == 0 { "M" } else { " L" },
                x_of(i),
                y_of(v[k])
            );
        }
        let _ = writeln!(
            s,
            r#"<path d="{d}" fill="none" stroke="{}" stroke-width="1.5"><title>p({})</title></path>"#,
            COLOURS[k],
            class.name()
        );
    }
    // Bands: predicted, then truth.
    let mut y = top + plot_h + 30.0;
    let band = |s: &mut String, classes: &[Action], label: &str, y: f32| {
        let _ = writeln!(
            s,
            r#"<text x="{}" y="{}" text-anchor="end">{label}</text>"#,
            left - 6.0,
            y + 13.0
        );
        let mut i = 0;
        while i < classes.len() {
            let c = classes[i];
            let mut j = i;
            while j < classes.len() && classes[j] == c {
                j += 1;
            }
            let _ = writeln!(
                s,
                r#"<rect x="{:.1}" y="{y}" width="{:.1}" height="{band_h}" fill="{}"><title>{} {i}–{}</title></rect>"#,
                x_of(i),
                (x_of(j) - x_of(i)).max(0.5),
                COLOURS[c.index()],
                c.name(),
                j - 1
            );
            i = j;
        }
    };
    band(&mut s, predicted, "found", y);
    if let Some(t) = truth {
        y += band_h + 8.0;
        band(&mut s, t, "truth", y);
    }
    // Legend.
    let ly = h - 14.0;
    for (k, class) in Action::ALL.iter().enumerate() {
        let x = left + 110.0 * k as f32;
        let _ = writeln!(
            s,
            r#"<rect x="{x}" y="{}" width="14" height="10" fill="{}"/><text x="{}" y="{ly}">{}</text>"#,
            ly - 9.0,
            COLOURS[k],
            x + 20.0,
            class.name()
        );
    }
    s.push_str("</svg>\n");
    s
}

fn escape(t: &str) -> String {
    t.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_plot_has_three_curves_and_both_bands() {
        let p = vec![[0.8, 0.1, 0.1]; 30];
        let pred = vec![Action::Screw; 30];
        let truth: Vec<Action> = (0..30)
            .map(|i| if i < 10 { Action::Other } else { Action::Screw })
            .collect();
        let svg = probability_plot(&p, &pred, Some(&truth), 30.0, "take <1>");
        assert_eq!(svg.matches("<path").count(), 3);
        assert!(svg.contains(">truth<") && svg.contains(">found<"));
        assert!(svg.contains("take &lt;1&gt;"));
        // One predicted run, two truth runs.
        assert_eq!(svg.matches("<rect x=").count() - 3, 3);
    }
}
