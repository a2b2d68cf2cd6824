//! `angioscope generate NAME -o FILE [--copies N] [--volume OUT.mha [--intensity] ...]`: a
//! phantom scene, its truth table beside it, and optionally the phantom imaged as a volume:
//! its lumen fractions, or a scan's intensities with the fractions beside them.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use angioscope::field::VesselField;
use angioscope::io::files::{Output, check_outputs, write_atomically};
use angioscope::io::volume::write_metaimage;
use angioscope::phantom::{
    Imaging, PHANTOMS, Sampling, Scan, ScanImage, build, design, scan, voxel_to_fit, voxelise,
};
use angioscope::scene::{Scene, parse_scene, save_scene, write_scene};
use angioscope::volume::Volume;
use anyhow::{Context, Result, anyhow};

use super::parse::{parse_dims, parse_range};

#[derive(clap::Args)]
pub struct Args {
    /// Phantom: tube, bend, stenosis, aneurysm, ellipse, crescent, carotid, tree.
    name: String,
    /// Output scene file (.ron); the true area goes to NAME.truth.csv beside it.
    #[arg(short, long)]
    output: PathBuf,
    /// Also write the phantom as an image (MetaImage .mha): each voxel the fraction of it
    /// inside the lumen, 0 to 1 (`reconstruct --fraction`), or with --intensity a scan.
    #[arg(long, value_name = "OUT.mha")]
    volume: Option<PathBuf>,
    /// Make the volume an intensity image, as a scan's: lumen 1 over background 0.2, times a
    /// smooth bias field (--bias), bright distractor blobs (1.3) a voxel's gap from the
    /// vessels (--distractors), then --blur and --noise (in units of the lumen's contrast
    /// over the background). The lumen fractions, the truth, go to OUT.fraction.mha beside it.
    #[arg(long, requires = "volume")]
    intensity: bool,
    /// The bias field's least and greatest factor over the grid [default: 0.5,1.5].
    #[arg(
        long,
        value_name = "LO,HI",
        value_parser = parse_range,
        requires = "intensity",
        allow_hyphen_values = true
    )]
    bias: Option<[f64; 2]>,
    /// How many distractors to place [default: one per 15 mm of centreline, at least 4];
    /// fewer where the grid has no room for them (a larger --dims gives it).
    #[arg(long, value_name = "N", requires = "intensity")]
    distractors: Option<usize>,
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
    /// Seed of the noise (and with --intensity, of the bias field and the distractors).
    #[arg(long, value_name = "N", default_value_t = 0, requires = "volume")]
    seed: u64,
    /// This many copies of the phantom side by side along x, as one scene (e.g. `tree
    /// --copies 7`: 2,191 sections), for measuring large scenes.
    #[arg(long, value_name = "N", default_value_t = 1, value_parser = clap::value_parser!(u16).range(1..=1000))]
    copies: u16,
}

pub fn run(args: Args) -> Result<()> {
    let truth = truth_path(&args.output);
    let fractions = args
        .volume
        .as_deref()
        .filter(|_| args.intensity)
        .map(fraction_path);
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
    if let Some(fractions) = &fractions {
        outputs.push(Output {
            flag: "the lumen fractions",
            path: fractions,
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
    if let Some((path, (image, imaged))) = volume {
        let started = Instant::now();
        let spinner = indicatif::ProgressBar::new_spinner().with_message("writing the volume");
        spinner.enable_steady_tick(Duration::from_millis(100));
        let (volume, what) = match &image {
            Image::Fractions(volume) => {
                write_metaimage(volume, path)?;
                (volume, "lumen fractions".to_string())
            }
            Image::Scan(image, scan) => {
                let fractions = fraction_path(path);
                write_metaimage(&image.intensity, path)?;
                write_metaimage(&image.fraction, &fractions)?;
                (&image.intensity, describe(image, scan, &args, &fractions))
            }
        };
        spinner.finish_and_clear();
        let [nx, ny, nz] = volume.dims;
        println!(
            "wrote {} ({nx}x{ny}x{nz} voxels of {:.4} mm, {what}; imaged in {:.2} s, written \
             in {:.2} s)",
            path.display(),
            volume.spacing.x,
            imaged.as_secs_f64(),
            started.elapsed().as_secs_f64()
        );
    }
    Ok(())
}

/// What `--volume` holds: the lumen fractions, or a scan (as `Scan` made it) and its truth.
enum Image {
    Fractions(Volume),
    Scan(Box<ScanImage>, Scan),
}

/// The scan's levels, bias range, distractors, blur and noise, and where its truth went.
fn describe(image: &ScanImage, scan: &Scan, args: &Args, fractions: &Path) -> String {
    let [lo, hi] = scan.bias;
    let room = if image.distractors.len() < image.requested {
        " (the grid has no room for more: a larger --dims gives it)"
    } else {
        ""
    };
    format!(
        "intensities: lumen {}, background {}, bias {lo} to {hi}, {} of {} distractors at \
         {}{room}, blur {} mm, noise {}; the lumen fractions, the truth, in {}",
        scan.lumen,
        scan.background,
        image.distractors.len(),
        image.requested,
        scan.distractor,
        args.blur,
        args.noise,
        fractions.display()
    )
}

/// The phantom `scene` imaged as `args` say (for the volume at `path`), with the time taken.
fn image(scene: &Scene, args: &Args, path: &Path) -> Result<(Image, Duration)> {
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
    let bar = super::progress_bar(0, "imaging");
    let progress = |done: usize, total: usize| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    };
    let cannot = || format!("{}: cannot image the phantom", path.display());
    let image = if args.intensity {
        let defaults = Scan::default();
        let wanted = Scan {
            bias: args.bias.unwrap_or(defaults.bias),
            distractors: args.distractors.or(defaults.distractors),
            ..defaults
        };
        let image = scan(&field, scene, &imaging, &wanted, &progress).with_context(cannot)?;
        Image::Scan(Box::new(image), wanted)
    } else {
        Image::Fractions(voxelise(&field, &imaging, &progress).with_context(cannot)?)
    };
    bar.finish_and_clear();
    Ok((image, started.elapsed()))
}

/// `dir/NAME.fraction.mha` for the intensity image `dir/NAME.mha`.
fn fraction_path(volume: &Path) -> PathBuf {
    let stem = volume
        .file_stem()
        .map_or("volume".into(), |s| s.to_string_lossy());
    volume.with_file_name(format!("{stem}.fraction.mha"))
}

/// `dir/NAME.truth.csv` for the scene `dir/NAME.ron`.
pub fn truth_path(scene: &Path) -> PathBuf {
    let stem = scene
        .file_stem()
        .map_or("scene".into(), |s| s.to_string_lossy());
    scene.with_file_name(format!("{stem}.truth.csv"))
}
