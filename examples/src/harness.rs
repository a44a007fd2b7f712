//! The examples' common shell: the bundled asset folder, the window, and the screenshot mode
//! (`--screenshot <file.png> --frames N`: render N frames at a fixed 1/30 s step, save the
//! window as PNG atomically, exit with status 0; any failure exits non-zero).

use std::path::{Path, PathBuf};
use std::time::Duration;

use bevy::prelude::*;
use bevy::render::view::screenshot::{Screenshot, ScreenshotCaptured};
use bevy::time::TimeUpdateStrategy;
use bevy::window::WindowResolution;

/// The repository's `assets/` folder (the bundled image sets, baked roadmaps and scene files),
/// or `$VISUAL_ROADMAP_ASSETS` when set.
pub fn assets_root() -> PathBuf {
    match std::env::var_os("VISUAL_ROADMAP_ASSETS") {
        Some(p) => PathBuf::from(p),
        None => Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets"),
    }
}

/// Command-line options every example takes.
#[derive(Resource, Debug, Clone, PartialEq, Default)]
pub struct RunOptions {
    /// Save the window to this PNG after [`RunOptions::frames`] frames, then exit.
    pub screenshot: Option<PathBuf>,
    /// Frames to render before the screenshot (default 150 = 5 s of simulated time).
    pub frames: u32,
    /// Seed of everything random in the scene (default 2018).
    pub seed: u64,
    /// Window size in pixels (default 1280 x 720).
    pub window: (u32, u32),
    /// Load the image set itself (`*.imageset.ron`, baked as it loads, with a progress bar)
    /// instead of the baked roadmap, where the example has one (`--from-images`).
    pub from_images: bool,
    /// Start with the camera close in front of the followed avatar's face, where the example
    /// has one (`--follow-closeup`).
    pub closeup: bool,
}

/// What `--help` prints.
pub const USAGE: &str = "options:
  --screenshot <file.png>  render --frames frames at a fixed 1/30 s step, save the window, exit
  --frames <N>             frames before the screenshot (default 150)
  --seed <N>               seed of the scene (default 2018)
  --window <W>x<H>         window size in pixels (default 1280x720)
  --from-images            bake the roadmap from its image set at start-up (a progress bar shows it)
  --follow-closeup         start with the camera close in front of the followed avatar's face
  --help                   this text";

impl RunOptions {
    /// Parses options from `args` (without the program name).
    pub fn parse(args: impl IntoIterator<Item = String>) -> Result<RunOptions, String> {
        let mut out = RunOptions {
            screenshot: None,
            frames: 150,
            seed: 2018,
            window: (1280, 720),
            from_images: false,
            closeup: false,
        };
        let mut it = args.into_iter();
        while let Some(a) = it.next() {
            let mut value = |name: &str| {
                it.next()
                    .ok_or_else(|| format!("{name} needs a value\n{USAGE}"))
            };
            match a.as_str() {
                "--screenshot" => out.screenshot = Some(PathBuf::from(value("--screenshot")?)),
                "--frames" => {
                    let v = value("--frames")?;
                    out.frames = v
                        .parse()
                        .ok()
                        .filter(|&n: &u32| n > 0)
                        .ok_or_else(|| format!("--frames {v:?}: give a whole number >= 1"))?;
                }
                "--seed" => {
                    let v = value("--seed")?;
                    out.seed = v
                        .parse()
                        .map_err(|_| format!("--seed {v:?}: give a whole number >= 0"))?;
                }
                "--window" => {
                    let v = value("--window")?;
                    out.window = v
                        .split_once('x')
                        .and_then(|(w, h)| Some((w.parse().ok()?, h.parse().ok()?)))
                        .filter(|&(w, h): &(u32, u32)| w >= 64 && h >= 64)
                        .ok_or_else(|| {
                            format!("--window {v:?}: give <width>x<height>, e.g. 1280x720")
                        })?;
                }
                "--from-images" => out.from_images = true,
                "--follow-closeup" => out.closeup = true,
                "--help" | "-h" => return Err(USAGE.to_string()),
                other => return Err(format!("unknown option {other:?}\n{USAGE}")),
            }
        }
        if let Some(p) = &out.screenshot
            && p.extension().is_none_or(|e| !e.eq_ignore_ascii_case("png"))
        {
            return Err(format!(
                "--screenshot {}: the file name must end in .png",
                p.display()
            ));
        }
        Ok(out)
    }

    /// Parses the process's arguments; prints the error and exits with status 2 on bad ones.
    pub fn from_env() -> RunOptions {
        match RunOptions::parse(std::env::args().skip(1)) {
            Ok(o) => o,
            Err(msg) => {
                eprintln!("{msg}");
                std::process::exit(2);
            }
        }
    }
}

/// An app with Bevy's default plugins, a 1280x720 window titled `title`, the bundled assets
/// folder, nearest-neighbour sampling (the roadmap images are small), and the screenshot mode
/// when `opts` asks for it. The caller adds its plugins and systems and runs it.
pub fn example_app(title: &str, opts: &RunOptions) -> App {
    let mut app = App::new();
    let assets = assets_root();
    app.add_plugins(
        DefaultPlugins
            .set(WindowPlugin {
                primary_window: Some(Window {
                    title: title.to_string(),
                    resolution: WindowResolution::new(opts.window.0, opts.window.1),
                    ..default()
                }),
                ..default()
            })
            .set(AssetPlugin {
                file_path: assets.to_string_lossy().into_owned(),
                ..default()
            })
            .set(ImagePlugin::default_nearest()),
    )
    .insert_resource(ClearColor(Color::srgb(0.80, 0.84, 0.88)))
    .insert_resource(opts.clone());
    if opts.screenshot.is_some() {
        // Simulated time advances 1/30 s per frame however slow the (software) renderer is,
        // so frame N shows the same moment on every machine.
        app.insert_resource(TimeUpdateStrategy::ManualDuration(Duration::from_secs_f64(
            1.0 / 30.0,
        )))
        .init_resource::<ScreenshotProgress>()
        .add_systems(Last, screenshot_after_frames);
    }
    app
}

/// Where the screenshot mode is.
#[derive(Resource, Debug, Default)]
struct ScreenshotProgress {
    frame: u32,
    requested: bool,
    /// `Some(ok)` once the capture was written (or failed).
    done: Option<bool>,
    done_frame: u32,
    /// Wall-clock start of the timed frames (from frame [`TIMING_FROM_FRAME`]).
    timed_from: Option<std::time::Instant>,
}

/// Frames left out of the frame-time figure (start-up: asset loads, pipeline compilation).
const TIMING_FROM_FRAME: u32 = 30;

/// Frames allowed after the request for the capture to arrive before giving up.
const CAPTURE_TIMEOUT_FRAMES: u32 = 600;

fn screenshot_after_frames(
    mut commands: Commands,
    opts: Res<RunOptions>,
    mut progress: ResMut<ScreenshotProgress>,
    mut exit: MessageWriter<AppExit>,
) {
    let Some(path) = opts.screenshot.clone() else {
        return;
    };
    progress.frame += 1;
    if progress.frame == TIMING_FROM_FRAME {
        progress.timed_from = Some(std::time::Instant::now());
    }
    if !progress.requested && progress.frame >= opts.frames {
        progress.requested = true;
        if let Some(t0) = progress.timed_from {
            let n = progress.frame - TIMING_FROM_FRAME;
            let secs = t0.elapsed().as_secs_f64();
            info!(
                "frames {TIMING_FROM_FRAME}..{}: {:.1} ms per frame (wall clock)",
                progress.frame,
                1000.0 * secs / n.max(1) as f64
            );
        }
        commands.spawn(Screenshot::primary_window()).observe(
            move |captured: On<ScreenshotCaptured>, mut progress: ResMut<ScreenshotProgress>| {
                let ok = match write_png_atomic(&captured.image, &path) {
                    Ok(()) => {
                        info!("screenshot saved to {}", path.display());
                        true
                    }
                    Err(e) => {
                        error!("cannot save the screenshot to {}: {e}", path.display());
                        false
                    }
                };
                progress.done = Some(ok);
            },
        );
    }
    match progress.done {
        Some(ok) => {
            // One more frame so the log line is flushed, then leave.
            progress.done_frame += 1;
            if progress.done_frame > 1 {
                exit.write(if ok {
                    AppExit::Success
                } else {
                    AppExit::error()
                });
            }
        }
        None if progress.requested && progress.frame > opts.frames + CAPTURE_TIMEOUT_FRAMES => {
            error!("no screenshot arrived {CAPTURE_TIMEOUT_FRAMES} frames after the request");
            exit.write(AppExit::error());
        }
        None => {}
    }
}

/// Writes `image` (RGB, alpha dropped) as PNG to a temporary file next to `path`, then renames
/// it over `path`: a reader never sees half a file.
fn write_png_atomic(image: &Image, path: &Path) -> Result<(), String> {
    let rgb = image
        .clone()
        .try_into_dynamic()
        .map_err(|e| format!("unsupported capture format: {e}"))?
        .to_rgb8();
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| format!("creating {}: {e}", dir.display()))?;
    }
    visual_roadmap::io::write_png_atomic(path, &rgb)
        .map_err(|e| format!("writing {}: {e}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(args: &[&str]) -> Result<RunOptions, String> {
        RunOptions::parse(args.iter().map(|s| s.to_string()))
    }

    #[test]
    fn options_parse_and_reject() {
        let o = parse(&["--screenshot", "out/a.png", "--frames", "12", "--seed", "5"]).unwrap();
        assert_eq!(o.screenshot, Some(PathBuf::from("out/a.png")));
        assert_eq!((o.frames, o.seed), (12, 5));
        assert_eq!(parse(&[]).unwrap().frames, 150);
        assert!(parse(&["--follow-closeup"]).unwrap().closeup);
        assert!(!parse(&[]).unwrap().closeup);
        assert!(parse(&["--frames", "0"]).unwrap_err().contains("--frames"));
        assert!(parse(&["--frames"]).unwrap_err().contains("needs a value"));
        assert!(
            parse(&["--screenshot", "a.jpg"])
                .unwrap_err()
                .contains(".png")
        );
        assert!(parse(&["--bogus"]).unwrap_err().contains("--bogus"));
        assert_eq!(parse(&["--window", "640x360"]).unwrap().window, (640, 360));
        assert!(
            parse(&["--window", "640"])
                .unwrap_err()
                .contains("--window")
        );
    }
}
