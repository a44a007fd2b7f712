//! Image-set reader benchmarks: `ImageSet::open` (header scan) and `load_pixels` (parallel
//! decode) over generated sets of 100x100 RGB PNGs.
//!
//! `cargo bench --bench imageset` runs the criterion groups. With `IMAGESET_PEAK=<n>` it
//! instead builds one set of n images, loads it once and prints the time and the peak
//! resident memory of open + load (`VmHWM`, reset after the set is written).

use std::hint::black_box;
use std::path::Path;
use std::time::Instant;

use criterion::{BenchmarkId, Criterion, Throughput};
use image::{Rgb, RgbImage};
use visual_roadmap::imageset::{ImageSet, PixelOptions};

/// A flat set of `n` 100x100 images: smooth gradients shifted per image (PNG-compressible,
/// like renders), written in parallel.
fn make_set(dir: &Path, n: usize) {
    use rayon::prelude::*;
    std::fs::create_dir_all(dir.join("images")).unwrap();
    (0..n).into_par_iter().for_each(|i| {
        let s = i as u32;
        let img = RgbImage::from_fn(100, 100, |x, y| {
            Rgb([
                ((x * 2 + s) % 256) as u8,
                ((y * 2 + s / 3) % 256) as u8,
                ((x + y + s * 7) % 256) as u8,
            ])
        });
        img.save(dir.join("images").join(format!("{i:05}.png")))
            .unwrap();
    });
}

fn peak_kib() -> u64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .unwrap_or(0)
}

/// User + system CPU seconds of this process so far (`/proc/self/stat`, 100 ticks/s).
fn cpu_secs() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    // Fields after the parenthesised command name start at field 3 (state), so utime and
    // stime (fields 14 and 15) are at 11 and 12.
    let rest = stat.rsplit_once(')').map_or("", |(_, r)| r);
    let f: Vec<&str> = rest.split_whitespace().collect();
    let tick = |k: usize| f.get(k).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    (tick(11) + tick(12)) / 100.0
}

fn peak_run(n: usize) {
    let dir = tempfile::tempdir().unwrap();
    let t = Instant::now();
    make_set(dir.path(), n);
    println!("wrote {n} images in {:.2} s", t.elapsed().as_secs_f64());
    // Reset the peak-RSS counter so only open + load count.
    let _ = std::fs::write("/proc/self/clear_refs", "5");
    let before = peak_kib();
    let t = Instant::now();
    let set = ImageSet::open(dir.path()).unwrap();
    let t_open = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let cpu = cpu_secs();
    let rows = set.load_pixels(&PixelOptions::default(), &|_| {}).unwrap();
    let t_load = t.elapsed().as_secs_f64();
    let cpu_ms = (cpu_secs() - cpu) * 1e3 / n as f64;
    let mib = (rows.len() * rows.dim()) as f64 / (1024.0 * 1024.0);
    println!(
        "n={n} open {t_open:.3} s, load_pixels {t_load:.2} s ({:.0} images/s, {} threads, \
         {cpu_ms:.3} CPU ms/image), \
         matrix {mib:.0} MiB, peak RSS {:.0} MiB (before open {:.0} MiB)",
        n as f64 / t_load,
        rayon::current_num_threads(),
        peak_kib() as f64 / 1024.0,
        before as f64 / 1024.0,
    );
}

fn benches(c: &mut Criterion) {
    let mut group = c.benchmark_group("imageset");
    group.sample_size(10);
    for n in [250usize, 1000] {
        let dir = tempfile::tempdir().unwrap();
        make_set(dir.path(), n);
        group.throughput(Throughput::Elements(n as u64));
        group.bench_with_input(BenchmarkId::new("open", n), &n, |b, _| {
            b.iter(|| black_box(ImageSet::open(dir.path()).unwrap()))
        });
        let set = ImageSet::open(dir.path()).unwrap();
        for (label, opts) in [
            ("load_rgb", PixelOptions::default()),
            (
                "load_gray_down2",
                PixelOptions {
                    grayscale: true,
                    downscale: 2,
                },
            ),
        ] {
            group.bench_with_input(BenchmarkId::new(label, n), &n, |b, _| {
                b.iter(|| black_box(set.load_pixels(&opts, &|_| {}).unwrap()))
            });
        }
    }
    group.finish();
}

fn main() {
    if let Some(n) = std::env::var("IMAGESET_PEAK")
        .ok()
        .and_then(|v| v.parse().ok())
    {
        peak_run(n);
        return;
    }
    let mut c = Criterion::default().configure_from_args();
    benches(&mut c);
    c.final_summary();
}
