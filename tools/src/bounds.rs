//! Every numeric option's range, checked before any work (the range in the message), and a
//! memory estimate before the big allocations, refused above
//! `min(80 % of RAM, --max-memory)` with the estimate in the message (docs/reliability.md).

use crate::cli::{Cli, Command, Experiment, Generate};
use anyhow::{Result, bail};
use std::path::PathBuf;
use visual_roadmap::repr::{MetricSpec, PixelSpec};

/// `value` within `lo..=hi`, else an error naming the option, the value and the range.
fn range<T: PartialOrd + std::fmt::Display + Copy>(
    flag: &str,
    value: T,
    lo: T,
    hi: T,
) -> Result<()> {
    if !(lo <= value && value <= hi) {
        bail!("{flag} {value} is out of range: give a value in {lo}..={hi}");
    }
    Ok(())
}

/// A finite `value` in `(lo, hi]` (`lo` excluded).
fn positive(flag: &str, value: f64, lo: f64, hi: f64) -> Result<()> {
    if !(value.is_finite() && value > lo && value <= hi) {
        bail!(
            "{flag} {value} is out of range: give a finite number greater than {lo} and at most {hi}"
        );
    }
    Ok(())
}

/// Parses `--max-memory`: bytes, or a number with a binary suffix `K`, `M`, `G`, `T`
/// (optionally followed by `iB` or `B`), e.g. `512M`, `1.5G`.
pub fn parse_memory(text: &str) -> Result<u64, String> {
    let t = text.trim();
    let t = t
        .strip_suffix("iB")
        .or_else(|| t.strip_suffix('B'))
        .unwrap_or(t);
    let (num, mult) = match t.chars().last() {
        Some(c @ ('K' | 'k' | 'M' | 'm' | 'G' | 'g' | 'T' | 't')) => {
            let shift = match c.to_ascii_uppercase() {
                'K' => 10,
                'M' => 20,
                'G' => 30,
                _ => 40,
            };
            (&t[..t.len() - 1], (1u64 << shift) as f64)
        }
        _ => (t, 1.0),
    };
    match num.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 && v * mult < 2f64.powi(62) => Ok((v * mult) as u64),
        _ => Err(format!(
            "{text:?} is not a memory size: write bytes or e.g. 512M, 8G"
        )),
    }
}

/// Total RAM from `/proc/meminfo` (`None` where there is none).
fn total_ram() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemTotal:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// The memory limit: `min(80 % of RAM, --max-memory)`.
pub fn memory_limit(cli: &Cli) -> u64 {
    let ram = total_ram().map_or(u64::MAX, |r| r / 5 * 4);
    cli.max_memory.map_or(ram, |m| m.min(ram))
}

fn gib(bytes: f64) -> String {
    format!("{:.2} GiB", bytes / (1u64 << 30) as f64)
}

/// Refuses an estimate above the limit.
fn memory(what: &str, estimate: f64, limit: u64, fix: &str) -> Result<()> {
    if estimate > limit as f64 {
        bail!(
            "{what} needs about {} of memory, more than the limit of {} (min of 80 % of RAM and --max-memory): {fix}",
            gib(estimate),
            gib(limit as f64)
        );
    }
    Ok(())
}

/// Checks a metric's text: weights finite, positive and at most 1e6 (so sums of weighted
/// distances stay finite in f32), projection dimensions in range.
fn metric(flag: &str, text: &str, seed: u64) -> Result<Option<usize>> {
    let Ok(spec) = MetricSpec::parse(text, &PixelSpec::default(), seed) else {
        return Ok(None); // the command reports the syntax error with its own message
    };
    let mut dims = None;
    let mut terms: Vec<(f64, MetricSpec)> = vec![(1.0, spec)];
    while let Some((w, m)) = terms.pop() {
        if !(w.is_finite() && w > 0.0 && w <= 1e6) {
            bail!(
                "{flag} {text:?}: weight {w} is out of range: give weights greater than 0 and at most 1e6"
            );
        }
        match m {
            MetricSpec::Combined(list) => {
                terms.extend(list.into_iter().map(|t| (t.weight, t.metric)))
            }
            MetricSpec::Projection { dims: d, .. } => {
                range(&format!("{flag} projection dimensions"), d, 1, 65_536)?;
                dims = Some(dims.unwrap_or(0).max(d));
            }
            _ => {}
        }
    }
    Ok(dims)
}

/// Pixels per image of a set (all views, RGB), `None` when it cannot be opened (the
/// command then reports why).
fn set_shape(set: &std::path::Path) -> Option<(usize, f64)> {
    let s = visual_roadmap::imageset::ImageSet::open(set).ok()?;
    let px: f64 = s
        .views()
        .iter()
        .map(|v| f64::from(v.width) * f64::from(v.height) * 3.0)
        .sum();
    Some((s.len(), px))
}

/// Validates every option of the command line before the command runs.
///
/// # Errors
/// The first option out of range (its range in the message) or the first estimate above
/// the memory limit.
pub fn validate(cli: &Cli) -> Result<()> {
    let limit = memory_limit(cli);
    match &cli.command {
        Command::Bake(a) => {
            let out = a.output_path();
            crate::outputs::check(&[("-o", &out)], &[("the image set", a.set.clone())])?;
            range("-k", a.k, 1, 1024)?;
            range("--downscale", a.downscale, 1, 64)?;
            range("--label-k", a.label_k, 1, 1024)?;
            range("--projection-dims", a.projection_dims, 1, 65_536)?;
            if let Some(c) = a.candidates {
                range("--candidates", c, a.k.max(1), 100_000)?;
            }
            let dims = metric("--metric", &a.metric, a.seed)?;
            if let Some((n, px)) = set_shape(&a.set) {
                let px = px / f64::from(a.downscale * a.downscale);
                // The representation (f32 per feature and image) and, for projections, the
                // projection matrix.
                let mut est = n as f64 * px * 4.0;
                for d in dims.into_iter().chain(a.fast.then_some(a.projection_dims)) {
                    est += px * d as f64 * 4.0 + n as f64 * d as f64 * 4.0;
                }
                memory(
                    "this bake",
                    est,
                    limit,
                    "use fewer projection dimensions, --downscale, or fewer images",
                )?;
            }
        }
        Command::Plan(a) => {
            if let Some(out) = &a.render {
                let mut inputs = vec![("the roadmap", a.roadmap.clone())];
                inputs.extend(a.obstacles.iter().map(|o| ("--obstacles", o.clone())));
                crate::outputs::check(&[("--render", out)], &inputs)?;
            }
            range("--render-scale", a.render_scale, 1, 64)?;
            if a.render.is_some()
                && let Ok(bytes) = std::fs::read(&a.roadmap)
                && let Ok(r) = visual_roadmap::roadmap::Roadmap::from_bytes(&bytes, &a.roadmap)
            {
                let w: f64 = r.views().iter().map(|v| f64::from(v.width)).sum();
                let h = r.views().iter().map(|v| v.height).max().unwrap_or(0);
                let s = f64::from(a.render_scale);
                memory(
                    "--render at this --render-scale",
                    w * f64::from(h) * 3.0 * s * s * 2.0,
                    limit,
                    "lower --render-scale",
                )?;
            }
        }
        Command::Evaluate(crate::commands::evaluate::Evaluate::Idle(a)) => {
            range("--avatars", a.avatars, 1, 100_000)?;
            positive("--minutes", a.minutes, 0.0, 600.0)?;
            // Per avatar and 60 Hz frame: the node visited and its time, and the statistics.
            let frames = a.minutes * 60.0 * 60.0;
            memory(
                "--avatars x --minutes",
                a.avatars as f64 * frames * 16.0,
                limit,
                "simulate fewer avatars or minutes",
            )?;
        }
        Command::Experiment(Experiment::LocalPlanners(a)) => {
            range("-k", a.k, 1, 1024)?;
            range("--rp-dims", a.rp_dims, 1, 65_536)?;
            positive("--segment-radius", f64::from(a.segment_radius), 0.0, 1e4)?;
            for &s in &a.sizes {
                range("--sizes", s, 2, 10_000_000)?;
            }
        }
        Command::Experiment(Experiment::BodySchema(a)) => {
            range("-k", a.k, 1, 1024)?;
            range("--targets", a.targets, 1, 1_000_000)?;
            range("--updates", a.updates, 0, 1_000_000)?;
            range("--size", a.size, 16, 1024)?;
            for &s in &a.sizes {
                range("--sizes", s, 2, 1_000_000)?;
            }
            if a.growing != 0 {
                range("--growing", a.growing, 2, 1_000_000)?;
            }
        }
        Command::Generate(Generate::Robot(a)) => {
            range("-n", a.count, 1, 10_000_000)?;
            range("--size", a.size, 8, 4096)?;
            let est = f64::from(a.size) * f64::from(a.size) * 3.0 * 64.0;
            memory("--size", est, limit, "use a smaller --size")?;
        }
        Command::Generate(Generate::Office(a)) => {
            range("-n", a.n, 1, 10_000_000)?;
            range("--exemplars", a.exemplars, 1, 10_000)?;
        }
        Command::Manifold(a) => {
            let outs: Vec<(&str, &PathBuf)> = [
                ("--json", a.json.as_ref()),
                ("--embedding", a.embedding.as_ref()),
                ("--plot", a.plot.as_ref()),
                ("--scatter", a.scatter.as_ref()),
            ]
            .into_iter()
            .filter_map(|(f, p)| p.map(|p| (f, p)))
            .collect();
            crate::outputs::check(&outs, &[("the roadmap", a.roadmap.clone())])?;
            range("--dims", a.dims, 2, 3)?;
        }
        Command::Atlas(a) => {
            crate::outputs::check(&[("-o", &a.output)], &[("the roadmap", a.roadmap.clone())])?;
            if let Some(c) = a.columns {
                range("--columns", c, 1, 65_536)?;
            }
            range("--padding", a.padding, 0, 64)?;
        }
        Command::ContactSheet(a) => {
            crate::outputs::check(&[("-o", &a.out)], &[("the image set", a.set.clone())])?;
            range("--tiles", a.tiles, 1, 10_000)?;
            range("--scale", a.scale, 1, 16)?;
            if let Some((_, px)) = set_shape(&a.set) {
                let s = f64::from(a.scale);
                memory(
                    "this contact sheet",
                    a.tiles as f64 * px * s * s,
                    limit,
                    "use fewer --tiles or a smaller --scale",
                )?;
            }
        }
        Command::Generate(Generate::Body(a)) => {
            range("-n", a.count, 1, 10_000_000)?;
            range("--size", a.size, 16, 1024)?;
        }
        Command::Reach(a) => range("-k", a.k, 1, 1024)?,
        Command::Body(_) => {}
        Command::Inspect(_) | Command::Export(_) | Command::Truth(_) => {}
    }
    Ok(())
}
