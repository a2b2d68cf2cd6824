//! `angioscope render FILE [--view inside|overview] [--camera X,Y,Z:LX,LY,LZ] [--size WxH]
//! [--orbit AZ,EL] [--colour plain|area] [--march hinted|exact] [--naive] -o OUT.png`

use std::path::PathBuf;
use std::time::Instant;

use angioscope::analysis::BranchProfile;
use angioscope::field::VesselField;
use angioscope::io::files::{Output, check_outputs};
use angioscope::io::png::save_png;
use angioscope::render::{Camera, Gpu, Marching, Renderer, Shot, ViewKind, WallColour, area_tint};
use angioscope::scene::Scene;
use anyhow::{Context, Result, bail, ensure};

use super::parse::{parse_camera, parse_orbit, parse_size};

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ViewArg {
    /// From the camera in the lumen.
    Inside,
    /// The whole tree from outside, with the skeleton and the camera's arrow.
    Overview,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum ColourArg {
    #[default]
    Plain,
    Area,
}

impl ColourArg {
    pub fn wall_colour(self) -> WallColour {
        match self {
            ColourArg::Plain => WallColour::Plain,
            ColourArg::Area => WallColour::Area,
        }
    }
}

/// How rays are marched ([`Marching::hinted`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum MarchArg {
    /// From the hint mesh's rasterized depth: F places the wall there in one or two
    /// evaluations; rays whose hint does not hold are marched exactly.
    #[default]
    Hinted,
    /// Every ray marched from the camera with certified steps: the reference.
    Exact,
}

impl MarchArg {
    pub fn hinted(self) -> bool {
        self == MarchArg::Hinted
    }
}

#[derive(clap::Args)]
pub struct Args {
    /// Scene file (.ron).
    file: PathBuf,
    #[arg(long, value_enum, default_value = "inside")]
    view: ViewArg,
    /// The inside camera, world mm: position and look-at point. Default: the scene's
    /// `camera`, else just inside its first section looking along the branch.
    #[arg(long, value_name = "X,Y,Z:LX,LY,LZ", value_parser = parse_camera, allow_hyphen_values = true)]
    camera: Option<Camera>,
    /// Image size in pixels.
    #[arg(long, value_name = "WxH", value_parser = parse_size, default_value = "640x360")]
    size: (u32, u32),
    /// The overview's orbit: azimuth and elevation of the viewing direction, degrees.
    #[arg(long, value_name = "AZ,EL", value_parser = parse_orbit, default_value = "-60,20", allow_hyphen_values = true)]
    orbit: (f64, f64),
    /// The wall's colour: the tissue's own, or by the local area stenosis against the
    /// branch's healthy trend (the lesion detector's reference): the own colour within 15%,
    /// amber at 40% narrower, yellow at 70%, white beyond; blue where wider.
    #[arg(long, value_enum, default_value = "plain")]
    colour: ColourArg,
    /// How rays are marched: from the hint mesh, or exactly from the camera.
    #[arg(long, value_enum, default_value = "hinted")]
    march: MarchArg,
    /// March without the acceleration grid (every section at every step, one global bound).
    #[arg(long)]
    naive: bool,
    /// Output PNG.
    #[arg(short, long)]
    output: PathBuf,
}

/// The inside camera: `camera`, else the scene's start. Warns when it is not in the lumen.
pub fn inside_camera(camera: Option<Camera>, scene: &Scene, field: &VesselField) -> Result<Camera> {
    let Some(camera) = camera.or_else(|| Camera::start(scene)) else {
        bail!("the scene has no sections to place a camera in; give --camera");
    };
    let f = field.value(camera.position);
    if f <= 0.0 {
        eprintln!(
            "warning: the camera at ({:.2}, {:.2}, {:.2}) is outside the lumen (F = {f:.4}): the \
             inside view shows the vessels from outside",
            camera.position.x, camera.position.y, camera.position.z
        );
    }
    Ok(camera)
}

pub fn run(args: Args) -> Result<()> {
    check_outputs(
        &[&args.file],
        &[Output {
            flag: "-o",
            path: &args.output,
            extensions: &["png"],
        }],
    )?;
    let (scene, field) = super::open(Some(&args.file))?;
    let camera = inside_camera(args.camera, &scene, &field)?;
    let bounds = field.bounds();
    ensure!(
        !bounds.is_empty(),
        "{}: the scene has no sections",
        args.file.display()
    );
    let gpu = Gpu::headless()?;
    let start = Instant::now();
    let mut renderer = Renderer::new(&gpu, &field, &scene)?;
    let wall_colour = args.colour.wall_colour();
    if wall_colour == WallColour::Area {
        let profiles: Vec<_> = (0..scene.branches.len())
            .map(|b| BranchProfile::new(&field, &scene, b))
            .collect();
        renderer.set_tint(&gpu, &area_tint(&scene, &field, &profiles));
    }
    let shot = Shot {
        kind: match args.view {
            ViewArg::Inside => ViewKind::Inside,
            ViewArg::Overview => ViewKind::Overview,
        },
        camera,
        orbit: Camera::orbit(&bounds, args.orbit.0, args.orbit.1),
        width: args.size.0,
        height: args.size.1,
        marching: Marching {
            hinted: args.march.hinted(),
            accelerated: !args.naive,
            wall_colour,
            ..Marching::default()
        },
    };
    let frame = renderer.render(&gpu, &shot)?;
    let elapsed = start.elapsed();
    save_png(&args.output, frame.width, frame.height, &frame.rgba)
        .with_context(|| format!("cannot write {}", args.output.display()))?;
    let hits = frame.depth.iter().filter(|&&d| d >= 0.0).count();
    let evaluations: u64 = frame.evaluations.iter().map(|&e| u64::from(e)).sum();
    let pixels = frame.depth.len().max(1);
    eprintln!(
        "{}: {}x{} {} view in {:.0} ms (load, bake and frame) on {}; {:.1}% of rays hit a wall, \
         {:.1} field evaluations per pixel",
        args.output.display(),
        frame.width,
        frame.height,
        match args.view {
            ViewArg::Inside => "inside",
            ViewArg::Overview => "overview",
        },
        elapsed.as_secs_f64() * 1e3,
        gpu.name(),
        100.0 * hits as f64 / pixels as f64,
        evaluations as f64 / pixels as f64
    );
    Ok(())
}
