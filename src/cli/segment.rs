//! `angioscope segment IN... --seed X,Y,Z [...] -o OUT.mha`: the vessels of a raw CT/MR
//! angiogram by the localized hybrid level set (docs/segmentation.md).

use std::path::{Path, PathBuf};
use std::time::Instant;

use angioscope::io::files::{Output, check_outputs};
use angioscope::io::png::save_png;
use angioscope::io::volume::{WRITTEN, name_inputs, read_volume_files, write_volume};
use angioscope::segment::preview::preview;
use angioscope::segment::seeds::read_seeds;
use angioscope::segment::{Method, Normalisation, Parameters, Roi, Segmented, segment};
use angioscope::volume::Volume;
use anyhow::{Result, anyhow, bail};
use glam::DVec3;

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum MethodArg {
    /// The thesis's model: local inside/outside means (local binary fitting).
    LocalizedHybrid,
    /// One global threshold (--threshold, default halfway from the background to the seeds).
    Hybrid,
    /// Global inside and outside means (Chan-Vese).
    ChanVese,
}

/// How to segment a raw image: shared by `segment` and `reconstruct --segment`.
#[derive(clap::Args)]
pub struct SegmentArgs {
    /// A point inside a vessel, world mm in the image's frame (LPS); repeat for more.
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true, value_parser = super::parse::parse_point)]
    pub seed: Vec<DVec3>,
    /// Seeds from a 3D Slicer markups file (.mrk.json, its coordinate system honoured) or a
    /// CSV table of x,y,z (LPS).
    #[arg(long, value_name = "FILE")]
    pub seeds: Option<PathBuf>,
    /// Bound the segmentation to a box, world mm: X0,Y0,Z0:X1,Y1,Z1.
    #[arg(long, value_name = "BOX", allow_hyphen_values = true, value_parser = super::parse::parse_box)]
    pub roi: Option<(DVec3, DVec3)>,
    /// The region model [default: localized-hybrid].
    #[arg(long, value_enum)]
    pub method: Option<MethodArg>,
    /// The hybrid model's threshold, in the image's units.
    #[arg(long, allow_hyphen_values = true)]
    pub threshold: Option<f64>,
    /// The most iterations [default: 400].
    #[arg(long, value_name = "N")]
    pub iterations: Option<usize>,
    /// Keep the result even when the run stops at --iterations before it converged.
    #[arg(long)]
    pub allow_unconverged: bool,
}

impl SegmentArgs {
    /// Whether any option beyond `--seed` was given.
    pub fn any_option(&self) -> bool {
        self.seeds.is_some()
            || self.roi.is_some()
            || self.method.is_some()
            || self.threshold.is_some()
            || self.iterations.is_some()
            || self.allow_unconverged
    }

    /// Every seed: `--seed` and those of `--seeds`.
    pub fn all_seeds(&self) -> Result<Vec<DVec3>> {
        let mut seeds = self.seed.clone();
        if let Some(file) = &self.seeds {
            seeds.extend(read_seeds(file)?);
        }
        if seeds.is_empty() {
            bail!("give at least one --seed X,Y,Z (or --seeds FILE) inside a vessel");
        }
        Ok(seeds)
    }

    pub fn parameters(&self) -> Parameters {
        Parameters {
            max_iterations: self
                .iterations
                .unwrap_or(Parameters::default().max_iterations),
            ..Parameters::default()
        }
    }

    /// `image` (read from `input`) segmented from `seeds`, with a progress bar; a run that
    /// did not converge is refused unless `--allow-unconverged`.
    pub fn segment(
        &self,
        image: &Volume,
        seeds: &[DVec3],
        input: &Path,
    ) -> Result<(Method, Segmented)> {
        let parameters = self.parameters();
        let method = self.method(image, seeds, input)?;
        let roi = self.roi.map(|(min, max)| Roi { min, max });
        let bar = super::progress_bar(parameters.max_iterations, "level set");
        let segmented = segment(image, seeds, roi, method, &parameters, &mut |p| {
            bar.set_position(p.iteration as u64);
            bar.set_message(format!(
                "{:.0} mm3 ({})",
                p.volume,
                if p.change.is_finite() {
                    format!("{:+.2}%", 100.0 * p.change)
                } else {
                    "-".into()
                }
            ));
        })
        .map_err(|e| anyhow!("{}: {e}", input.display()))?;
        bar.finish_and_clear();
        if !segmented.converged && !self.allow_unconverged {
            bail!(
                "{}: the level set did not converge in {} iterations (its volume still changes by \
                 more than {}% over {}); nothing written: raise --iterations, or give \
                 --allow-unconverged to keep it as it is",
                input.display(),
                segmented.iterations,
                100.0 * parameters.tolerance,
                parameters.window
            );
        }
        Ok((method, segmented))
    }

    /// The method named, the hybrid's default threshold taken halfway between the image's
    /// median and the seeds' median level.
    fn method(&self, image: &Volume, seeds: &[DVec3], input: &Path) -> Result<Method> {
        Ok(match self.method.unwrap_or(MethodArg::LocalizedHybrid) {
            MethodArg::LocalizedHybrid => Method::LocalizedHybrid,
            MethodArg::ChanVese => Method::ChanVese,
            MethodArg::Hybrid => {
                let threshold = match self.threshold {
                    Some(t) if t.is_finite() => t,
                    Some(t) => bail!("--threshold {t}: it must be a finite number"),
                    None => {
                        let n = Normalisation::measure(image, seeds)
                            .map_err(|e| anyhow!("{}: {e}", input.display()))?;
                        0.5 * (n.background + n.vessel)
                    }
                };
                Method::Hybrid { threshold }
            }
        })
    }
}

/// What a scene's notes say of the segmentation it was made from.
pub fn notes(method: Method, seeds: &[DVec3], s: &Segmented) -> String {
    let p = Parameters::default();
    let points: Vec<String> = seeds
        .iter()
        .map(|q| format!("({:.2}, {:.2}, {:.2})", q.x, q.y, q.z))
        .collect();
    format!(
        "Segmented by `angioscope segment` ({method}; dt {}, alpha {}, beta {}, sigma {} mm, \
         eps {} mm, lambda {}/{}) from {} seed{} {}: {} after {} iterations, {:.0} mm3, \
         {} component{} kept, {} discarded; intensities normalised from {:.4} (background) and \
         {:.4} (seeds).",
        p.dt,
        p.alpha,
        p.beta,
        p.sigma,
        p.eps,
        p.lambda1,
        p.lambda2,
        seeds.len(),
        if seeds.len() == 1 { "" } else { "s" },
        points.join(", "),
        if s.converged {
            "converged"
        } else {
            "not converged"
        },
        s.iterations,
        s.volume,
        s.components.kept,
        if s.components.kept == 1 { "" } else { "s" },
        s.components.discarded,
        s.normalisation.background,
        s.normalisation.vessel,
    )
}

#[derive(clap::Args)]
pub struct Args {
    /// The image: MetaImage (.mha, .mhd), NIfTI-1 (.nii, .nii.gz), NRRD (.nrrd, .nhdr) or
    /// DICOM (a file, a directory of a series' files, or the files themselves, several
    /// paths).
    #[arg(required = true, value_name = "INPUT")]
    input: Vec<PathBuf>,
    #[command(flatten)]
    series: super::parse::SeriesArg,
    #[command(flatten)]
    segmenting: SegmentArgs,
    /// Write a 0/1 label map instead of the level set.
    #[arg(long)]
    mask: bool,
    /// Also draw the slice through the first seed with the segmentation's contour (PNG).
    #[arg(long, value_name = "OUT.png")]
    preview: Option<PathBuf>,
    /// Print a JSON summary on stdout.
    #[arg(long)]
    json: bool,
    /// The output: the level set (mm, positive inside: `reconstruct --inside positive`) or,
    /// with --mask, the label map, on the input's grid: MetaImage (.mha), NRRD (.nrrd) or
    /// NIfTI-1 (.nii, .nii.gz).
    #[arg(short, long)]
    output: PathBuf,
}

pub fn run(args: Args) -> Result<()> {
    let mut outputs = vec![Output {
        flag: "-o",
        path: &args.output,
        extensions: &WRITTEN,
    }];
    if let Some(path) = &args.preview {
        outputs.push(Output {
            flag: "--preview",
            path,
            extensions: &["png"],
        });
    }
    let inputs: Vec<&Path> = args.input.iter().map(PathBuf::as_path).collect();
    check_outputs(&inputs, &outputs)?;
    let input = name_inputs(&args.input);
    let seeds = args.segmenting.all_seeds()?;
    let started = Instant::now();
    let image = read_volume_files(&args.input, args.series.series.as_deref())?;
    let (method, segmented) = args.segmenting.segment(&image, &seeds, &input)?;
    let out = if args.mask {
        Volume {
            data: segmented
                .level_set
                .data
                .iter()
                .map(|&p| if p > 0.0 { 1.0 } else { 0.0 })
                .collect(),
            ..segmented.level_set.clone()
        }
    } else {
        segmented.level_set.clone()
    };
    let picture = args
        .preview
        .as_ref()
        .map(|_| preview(&image, &segmented.level_set, &seeds));
    write_volume(&out, &args.output)?;
    if let (Some(path), Some(p)) = (&args.preview, &picture) {
        save_png(path, p.width, p.height, &p.rgba)
            .map_err(|e| anyhow!("{}: cannot write: {e}", path.display()))?;
        eprintln!(
            "{}: slice {} of {} (i to the right, j down) with the contour",
            path.display(),
            p.slice,
            image.dims[2]
        );
    }
    let seconds = started.elapsed().as_secs_f64();
    report(&args, &input, &segmented, method, seeds.len(), seconds);
    Ok(())
}

fn report(args: &Args, input: &Path, s: &Segmented, method: Method, seeds: usize, seconds: f64) {
    let c = &s.components;
    let voxel = s.level_set.spacing.element_product();
    for &n in &c.seeds_lost {
        eprintln!("warning: seed {n} ended outside the segmentation");
    }
    if args.json {
        let summary = serde_json::json!({
            "input": input.display().to_string(),
            "output": args.output.display().to_string(),
            "method": method.to_string(),
            "seeds": seeds,
            "iterations": s.iterations,
            "converged": s.converged,
            "volume_mm3": s.volume,
            "components_kept": c.kept,
            "components_discarded": c.discarded,
            "discarded_mm3": c.discarded_voxels as f64 * voxel,
            "seeds_lost": c.seeds_lost,
            "background": s.normalisation.background,
            "vessel": s.normalisation.vessel,
            "non_finite_voxels": s.normalisation.non_finite,
            "band_voxel_iterations": s.band_voxels,
            "setup_seconds": s.setup_seconds,
            "per_iteration": s.costs.iter().map(|c| serde_json::json!({
                "band": c.band,
                "ms": 1e3 * c.seconds,
            })).collect::<Vec<_>>(),
            "seconds": seconds,
            "output_values": if args.mask { "mask 0/1" } else { "level set, mm, positive inside" },
        });
        println!("{summary:#}");
    }
    eprintln!(
        "{}: {:.0} mm3 in {} component{} ({} discarded, {:.0} mm3), {} after {} iterations, \
         {:.1} s; {}",
        args.output.display(),
        s.volume,
        c.kept,
        if c.kept == 1 { "" } else { "s" },
        c.discarded,
        c.discarded_voxels as f64 * voxel,
        if s.converged {
            "converged"
        } else {
            "not converged"
        },
        s.iterations,
        seconds,
        if args.mask {
            "a 0/1 mask".to_string()
        } else {
            format!(
                "a level set in mm, positive inside, clamped to +-{:.2} (reconstruct --inside positive)",
                s.band_width
            )
        }
    );
}
