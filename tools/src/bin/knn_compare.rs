//! Timing / dump binary for `scripts/compare_knn.py`: builds k-NN lists over a `u8` `.npy`
//! matrix (n x d) with our exact and approximate builders, prints one JSON line per builder
//! and writes the neighbour ids as raw little-endian `u32` (n x k).
//!
//! ```text
//! knn_compare --data X.npy --k 10 [--mode exact|approx|both] [--coarse-dim 64]
//!             [--candidates 48] [--group 16] [--seed 1] [--out PREFIX]
//! ```

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Parser;
use visual_roadmap::knn::{self, ApproxParams, KnnLists};
use visual_roadmap::matrix::U8Rows;
use visual_roadmap::repr::{GaussianProjection, PixelL2};

/// Build k-NN lists over a u8 .npy matrix and report timings as JSON lines.
#[derive(Parser)]
struct Args {
    /// A 2-D C-order `.npy` of dtype uint8 (one image per row).
    #[arg(long)]
    data: PathBuf,
    /// Neighbours per image.
    #[arg(long, default_value_t = 10)]
    k: usize,
    /// Which builders to run: exact, approx or both.
    #[arg(long, default_value = "both")]
    mode: String,
    /// Random-projection dimension of the coarse space.
    #[arg(long, default_value_t = 64)]
    coarse_dim: usize,
    /// Candidates per image from the coarse space.
    #[arg(long)]
    candidates: Option<usize>,
    /// Re-rank group size.
    #[arg(long)]
    group: Option<usize>,
    /// Projection seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Output prefix: writes PREFIX_exact.u32 / PREFIX_approx.u32 (raw LE u32, n x k).
    #[arg(long)]
    out: Option<PathBuf>,
}

/// Reads a 2-D uint8 C-order `.npy` (format 1.x / 2.x / 3.x).
fn read_npy_u8(path: &Path) -> Result<U8Rows> {
    let mut bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" {
        bail!("{} is not a .npy file (bad magic)", path.display());
    }
    let (hlen, start) = if bytes[6] == 1 {
        (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10)
    } else {
        (
            u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
            12,
        )
    };
    let header =
        std::str::from_utf8(&bytes[start..start + hlen]).context("npy header is not text")?;
    if !(header.contains("'|u1'") || header.contains("'u1'")) {
        bail!(
            "{}: dtype must be uint8, header is {header}",
            path.display()
        );
    }
    if header.contains("'fortran_order': True") {
        bail!(
            "{}: Fortran-order arrays are not supported; save with np.ascontiguousarray",
            path.display()
        );
    }
    let shape = header
        .split("'shape':")
        .nth(1)
        .and_then(|s| s.split('(').nth(1))
        .and_then(|s| s.split(')').next())
        .context("npy header has no shape")?;
    let dims: Vec<usize> = shape
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(str::parse)
        .collect::<Result<_, _>>()?;
    let [n, d] = dims[..] else {
        bail!(
            "{}: expected a 2-D array, shape is ({shape})",
            path.display()
        )
    };
    // In place: no second copy of a 600 MB set.
    bytes.drain(..start + hlen);
    let data = bytes;
    if data.len() != n * d {
        bail!(
            "{}: {} data bytes, shape ({n}, {d}) needs {}",
            path.display(),
            data.len(),
            n * d
        );
    }
    Ok(U8Rows::new(n, d, data))
}

fn write_ids(prefix: &Path, tag: &str, lists: &KnnLists) -> Result<()> {
    let path = PathBuf::from(format!("{}_{tag}.u32", prefix.display()));
    let bytes: Vec<u8> = lists
        .neighbors_flat()
        .iter()
        .flat_map(|j| j.to_le_bytes())
        .collect();
    visual_roadmap::io::write_atomic(&path, &bytes)?;
    Ok(())
}

fn run(args: Args) -> Result<()> {
    let t = Instant::now();
    let rows = read_npy_u8(&args.data)?;
    let metric = PixelL2::new(&rows);
    eprintln!(
        "loaded {} x {} in {:.2}s, kernel {:?}, {} threads",
        rows.len(),
        rows.dim(),
        t.elapsed().as_secs_f64(),
        metric.kernel(),
        rayon::current_num_threads()
    );
    let mut exact_lists = None;
    if args.mode == "exact" || args.mode == "both" {
        let t = Instant::now();
        let lists = knn::exact(&metric, args.k, &|_| {})?;
        let secs = t.elapsed().as_secs_f64();
        println!(
            r#"{{"builder":"exact","secs":{secs:.4},"n":{},"dim":{},"k":{}}}"#,
            rows.len(),
            rows.dim(),
            args.k
        );
        if let Some(p) = &args.out {
            write_ids(p, "exact", &lists)?;
        }
        exact_lists = Some(lists);
    }
    if args.mode == "approx" || args.mode == "both" {
        let mut params = ApproxParams::default();
        params.candidates = args.candidates.unwrap_or(params.candidates);
        params.group_size = args.group.unwrap_or(params.group_size);
        let t = Instant::now();
        let proj = GaussianProjection::new(rows.dim(), args.coarse_dim, args.seed)?;
        let coarse = proj.project(&rows)?;
        let proj_secs = t.elapsed().as_secs_f64();
        let lists = knn::approximate(&metric, &coarse, args.k, &params, &|_| {})?;
        let secs = t.elapsed().as_secs_f64();
        let rec = exact_lists.as_ref().map(|e| knn::recall(&lists, e));
        let rec_s = rec.map_or("null".to_string(), |r| format!("{:.6}", r.mean));
        let worst_s = rec.map_or("null".to_string(), |r| format!("{:.3}", r.worst));
        println!(
            r#"{{"builder":"approx","secs":{secs:.4},"projection_secs":{proj_secs:.4},"coarse_dim":{},"candidates":{},"group":{},"recall":{rec_s},"worst":{worst_s}}}"#,
            args.coarse_dim, params.candidates, params.group_size
        );
        if let Some(p) = &args.out {
            write_ids(p, "approx", &lists)?;
        }
    }
    Ok(())
}

fn main() -> ExitCode {
    tracing_subscriber::fmt()
        .with_env_filter(tracing_subscriber::EnvFilter::from_default_env())
        .with_writer(std::io::stderr)
        .init();
    match run(Args::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
