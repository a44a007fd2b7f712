//! `check_screenshot <file.png>...`: fails (exit 1) unless every screenshot looks like a
//! rendered scene: at least 320 x 240, 200 colours, 5 % of the pixels off the commonest
//! colour (a blank window is one colour), mean luma neither black nor white.
//! Used by `scripts/screenshot-examples.sh` on the examples' `--screenshot` output.

use std::collections::BTreeSet;
use std::process::ExitCode;

/// Figures of one screenshot.
struct Figures {
    width: u32,
    height: u32,
    distinct: usize,
    /// Share of pixels that differ from the most common colour.
    varied: f64,
    mean_luma: f64,
}

fn measure(path: &str) -> Result<Figures, String> {
    let img = image::open(path)
        .map_err(|e| format!("{path}: cannot read it as an image: {e}"))?
        .into_rgb8();
    let mut counts = std::collections::HashMap::<[u8; 3], u64>::new();
    let mut luma = 0.0;
    for p in img.pixels() {
        *counts.entry(p.0).or_default() += 1;
        luma += 0.299 * p[0] as f64 + 0.587 * p[1] as f64 + 0.114 * p[2] as f64;
    }
    let n = (img.width() as u64 * img.height() as u64).max(1);
    let top = counts.values().copied().max().unwrap_or(0);
    let distinct: BTreeSet<_> = counts.keys().collect();
    Ok(Figures {
        width: img.width(),
        height: img.height(),
        distinct: distinct.len(),
        varied: 1.0 - top as f64 / n as f64,
        mean_luma: luma / n as f64,
    })
}

fn main() -> ExitCode {
    let paths: Vec<String> = std::env::args().skip(1).collect();
    if paths.is_empty() {
        eprintln!("usage: check_screenshot <file.png>...");
        return ExitCode::from(2);
    }
    let mut ok = true;
    for path in &paths {
        match measure(path) {
            Ok(f) => {
                let good = f.width >= 320
                    && f.height >= 240
                    && f.distinct >= 200
                    && f.varied >= 0.05
                    && (20.0..=235.0).contains(&f.mean_luma);
                println!(
                    "{} {path}: {}x{}, {} colours, {:.0} % off the commonest colour, mean luma {:.0}",
                    if good { "ok  " } else { "BAD " },
                    f.width,
                    f.height,
                    f.distinct,
                    100.0 * f.varied,
                    f.mean_luma
                );
                ok &= good;
            }
            Err(e) => {
                eprintln!("BAD  {e}");
                ok = false;
            }
        }
    }
    if ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    }
}
