//! `angioscope generate NAME -o FILE [--copies N] [--volume OUT.mha ...]`: a phantom scene,
//! its truth table beside it, and optionally the phantom imaged as a volume.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use angioscope::field::VesselField;
use angioscope::files::{Output, check_outputs, write_atomically};
use angioscope::phantom::{Imaging, PHANTOMS, Sampling, build, design, voxel_to_fit, voxelise};
use angioscope::reconstruct::Volume;
use angioscope::reconstruct::volume::write_metaimage;
use angioscope::scene::{Scene, parse_scene, save_scene, write_scene};
use anyhow::{Context, Result, anyhow};

#[derive(clap::Args)]
pub struct Args {
    /// Phantom: tube, bend, stenosis, aneurysm, ellipse, crescent, carotid, tree.
    name: String,
    /// Output scene file (.ron); the true area goes to NAME.truth.csv beside it.
    #[arg(short, long)]
    output: PathBuf,
    /// Also write the phantom as an image (MetaImage .mha): each voxel the fraction of it
    /// inside the lumen, 0 to 1 (`reconstruct --fraction`).
    #[arg(long, value_name = "OUT.mha")]
    volume: Option<PathBuf>,
    /// Voxel size, mm [default: 0.5, or with --dims the size that fits the phantom].
    #[arg(
        long,
        value_name = "MM",
        requires = "volume",
        allow_hyphen_values = true
    )]
    voxel: Option<f64>,
    /// A fixed grid centred on the phantom instead of its bounds and a 3-voxel margin.
    #[arg(
        long,
        value_name = "NXxNYxNZ",
        value_parser = parse_dims,
        requires = "volume",
        allow_hyphen_values = true
    )]
    dims: Option<[usize; 3]>,
    /// Standard deviation of additive Gaussian noise, in units of the lumen's contrast.
    #[arg(
        long,
        value_name = "SD",
        default_value_t = 0.0,
        requires = "volume",
        allow_hyphen_values = true
    )]
    noise: f64,
    /// Standard deviation of a Gaussian blur (the scanner's point-spread), mm.
    #[arg(
        long,
        value_name = "MM",
        default_value_t = 0.0,
        requires = "volume",
        allow_hyphen_values = true
    )]
    blur: f64,
    /// Seed of the noise.
    #[arg(long, value_name = "N", default_value_t = 0, requires = "volume")]
    seed: u64,
    /// This many copies of the phantom side by side along x, as one scene (e.g. `tree
    /// --copies 7`: 2,191 sections), for measuring large scenes.
    #[arg(long, value_name = "N", default_value_t = 1, value_parser = clap::value_parser!(u16).range(1..=1000))]
    copies: u16,
}

/// `NXxNYxNZ`, three positive voxel counts.
fn parse_dims(text: &str) -> Result<[usize; 3], String> {
    let counts = text
        .split(['x', 'X'])
        .map(|n| n.trim().parse::<usize>().ok().filter(|&n| n > 0))
        .collect::<Option<Vec<usize>>>();
    match counts.as_deref() {
        Some(&[nx, ny, nz]) => Ok([nx, ny, nz]),
        _ => Err(format!(
            "'{text}' is not NXxNYxNZ (three positive counts, e.g. 512x512x200)"
        )),
    }
}

pub fn run(args: Args) -> Result<()> {
    let truth = truth_path(&args.output);
    let mut outputs = vec![
        Output {
            flag: "-o",
            path: &args.output,
            extensions: &["ron"],
        },
        Output {
            flag: "the truth table",
            path: &truth,
            extensions: &["csv"],
        },
    ];
    if let Some(volume) = &args.volume {
        outputs.push(Output {
            flag: "--volume",
            path: volume,
            extensions: &["mha"],
        });
    }
    check_outputs(&[], &outputs)?;
    let design = design(&args.name).ok_or_else(|| {
        anyhow!(
            "unknown phantom {:?}; known: {}",
            args.name,
            PHANTOMS.join(", ")
        )
    })?;
    let phantom = build(&design, &Sampling::default())?;
    let phantom = match args.copies {
        1 => phantom,
        n => phantom.tiled(usize::from(n)),
    };
    let text = write_scene(&phantom.scene);
    parse_scene(&text, &args.output.display().to_string())
        .context("the generated scene fails its own checks")?;
    // Imaged before anything is written, so that bad imaging parameters leave no files.
    let volume = match &args.volume {
        Some(path) => Some((path, image(&phantom.scene, &args, path)?)),
        None => None,
    };
    save_scene(&phantom.scene, &args.output)?;
    let mut csv = String::from("branch,s,area\n");
    for (b, s, a) in &phantom.truth {
        csv.push_str(&format!("{b},{s},{a}\n"));
    }
    write_atomically(&truth, csv.as_bytes())
        .with_context(|| format!("{}: cannot write", truth.display()))?;
    let sections = phantom.scene.section_count();
    println!(
        "wrote {} ({} branches, {sections} sections) and {}",
        args.output.display(),
        phantom.scene.branches.len(),
        truth.display()
    );
    if let Some((path, (volume, imaged))) = volume {
        let started = Instant::now();
        let spinner = indicatif::ProgressBar::new_spinner().with_message("writing the volume");
        spinner.enable_steady_tick(Duration::from_millis(100));
        write_metaimage(&volume, path)?;
        spinner.finish_and_clear();
        let [nx, ny, nz] = volume.dims;
        println!(
            "wrote {} ({nx}x{ny}x{nz} voxels of {:.4} mm, lumen fractions; imaged in {:.2} s, \
             written in {:.2} s)",
            path.display(),
            volume.spacing.x,
            imaged.as_secs_f64(),
            started.elapsed().as_secs_f64()
        );
    }
    Ok(())
}

/// The phantom `scene` imaged as `args` say (for the volume at `path`), with the time taken.
fn image(scene: &Scene, args: &Args, path: &Path) -> Result<(Volume, Duration)> {
    let started = Instant::now();
    let field = VesselField::new(scene).context("the generated scene has no field")?;
    let voxel = match (args.voxel, args.dims) {
        (Some(voxel), _) => voxel,
        (None, Some(dims)) => voxel_to_fit(&field, dims),
        (None, None) => Imaging::default().voxel,
    };
    let imaging = Imaging {
        voxel,
        dims: args.dims,
        noise: args.noise,
        blur: args.blur,
        seed: args.seed,
    };
    let bar = super::progress_bar(0, "voxelising");
    let volume = voxelise(&field, &imaging, &|done, total| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    })
    .with_context(|| format!("{}: cannot image the phantom", path.display()))?;
    bar.finish_and_clear();
    Ok((volume, started.elapsed()))
}

/// `dir/NAME.truth.csv` for the scene `dir/NAME.ron`.
pub fn truth_path(scene: &Path) -> PathBuf {
    let stem = scene
        .file_stem()
        .map_or("scene".into(), |s| s.to_string_lossy());
    scene.with_file_name(format!("{stem}.truth.csv"))
}
