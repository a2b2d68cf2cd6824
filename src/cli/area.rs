//! `angioscope area FILE [--branch N | --path A,B,...] [--step MM] [--csv F] [--plot F] [--json]`

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use angioscope::analysis::area::DEFAULT_STEP;
use angioscope::analysis::lesions::{Trend, healthy_trend};
use angioscope::analysis::paths::{path_spans, root_to_leaf_paths};
use angioscope::analysis::{
    AreaCurve, Lesion, LesionConfig, LesionKind, PlotPath, area_curve, branch_centerline,
    find_lesions, plot_area,
};
use angioscope::field::VesselField;
use angioscope::io::files::{Output, check_outputs, write_atomically};
use angioscope::scene::Scene;
use anyhow::{Context, Result, bail};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use serde::Serialize;

#[derive(clap::Args)]
pub struct Args {
    /// Scene file (.ron); the embedded default scene without it.
    file: Option<PathBuf>,
    /// Only this branch: its index, as `info` lists them, or its name.
    #[arg(long, conflicts_with = "path")]
    branch: Option<String>,
    /// Only these branches, each the child of the one before (a root first for the whole
    /// path; indices or names, comma separated), plotted on one s axis: each child's s
    /// continues from where it leaves its parent. Without --branch and --path the plot has
    /// every root-to-leaf path.
    #[arg(long, value_delimiter = ',')]
    path: Option<Vec<String>>,
    /// Sample spacing along the centreline, mm.
    #[arg(long, default_value_t = DEFAULT_STEP)]
    step: f64,
    /// Write every sample as CSV (`-` for stdout): branch, name, s, x, y, z, area,
    /// ce_diameter, feret_min, feret_max, area_stenosis, ce_diameter_stenosis, junction.
    #[arg(long)]
    csv: Option<PathBuf>,
    /// Plot area and diameter against s along each path, the healthy trend dashed, stenoses
    /// red and dilations blue (.png or .svg).
    #[arg(long)]
    plot: Option<PathBuf>,
    /// Print the curves and their lesions as JSON instead of the table.
    #[arg(long)]
    json: bool,
}

/// One branch's area curve, its healthy trend and the lesions found on it.
#[derive(Serialize)]
pub struct BranchArea {
    #[serde(flatten)]
    pub curve: AreaCurve,
    /// The healthy diameter trend every percentage is relative to (`None` with fewer than two
    /// samples away from junctions).
    pub trend: Option<Trend>,
    pub lesions: Vec<PlacedLesion>,
}

/// A lesion with where it is: its branch and its extreme's world point.
#[derive(Serialize)]
pub struct PlacedLesion {
    #[serde(flatten)]
    pub lesion: Lesion,
    pub branch: usize,
    pub branch_name: String,
    /// The centreline point at `s`, world mm (the scene's frame).
    pub point: [f64; 3],
}

/// The branch `--branch` names: an index, else a name (exactly one branch must have it).
pub fn branch_by_name(scene: &Scene, text: &str) -> Result<usize> {
    branch_named(scene, "--branch", text)
}

/// The branch `text` names for `flag`, as [`branch_by_name`].
fn branch_named(scene: &Scene, flag: &str, text: &str) -> Result<usize> {
    let count = scene.branches.len();
    if let Ok(b) = text.parse::<usize>() {
        if b >= count {
            bail!(
                "{flag} {b}: the scene has {count} branches (0..{})",
                count.saturating_sub(1)
            );
        }
        return Ok(b);
    }
    let named: Vec<usize> = (0..count)
        .filter(|&b| scene.branches[b].name == text)
        .collect();
    match named[..] {
        [b] => Ok(b),
        [] => bail!(
            "{flag} \"{text}\": no branch has that name; the scene's branches: {}",
            scene
                .branches
                .iter()
                .enumerate()
                .map(|(b, x)| format!("{b} \"{}\"", x.name))
                .collect::<Vec<_>>()
                .join(", ")
        ),
        _ => bail!("{flag} \"{text}\": branches {named:?} all have that name; give the index"),
    }
}

/// Area curves of `branches` (all when `None`), in that order, at `step` mm, with a
/// progress bar.
pub fn measure(
    scene: &Scene,
    field: &VesselField,
    branches: Option<&[usize]>,
    step: f64,
) -> Result<Vec<BranchArea>> {
    if !(step > 0.0 && step.is_finite()) {
        bail!("--step {step} must be a positive number of mm");
    }
    let ids: Vec<usize> = match branches {
        Some(b) => b.to_vec(),
        None => (0..scene.branches.len()).collect(),
    };
    let bar = ProgressBar::new(ids.len() as u64).with_style(
        ProgressStyle::with_template("{msg:>12} [{bar:30}] {pos}/{len} branches ({eta} left)")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    bar.set_message("area curves");
    // Branches in parallel: a tree of many short branches keeps every core busy, a few long
    // ones parallelise inside area_curve as well.
    let out = ids
        .into_par_iter()
        .map(|b| {
            let name = &scene.branches[b].name;
            let curve = area_curve(field, scene, b, step)
                .with_context(|| format!("branch {b} \"{name}\""))?;
            let config = LesionConfig::default();
            let centerline = branch_centerline(scene, b)?;
            let lesions = find_lesions(&curve, &config)
                .into_iter()
                .map(|lesion| PlacedLesion {
                    point: centerline.point(lesion.s).to_array(),
                    lesion,
                    branch: b,
                    branch_name: name.clone(),
                })
                .collect();
            bar.inc(1);
            Ok(BranchArea {
                trend: healthy_trend(&curve, &config),
                curve,
                lesions,
            })
        })
        .collect::<Result<Vec<_>>>();
    bar.finish_and_clear();
    out
}

pub fn run(args: Args) -> Result<()> {
    let mut outputs = Vec::new();
    if let Some(csv) = &args.csv {
        outputs.push(Output {
            flag: "--csv",
            path: csv,
            extensions: &["csv"],
        });
    }
    if let Some(plot) = &args.plot {
        outputs.push(Output {
            flag: "--plot",
            path: plot,
            extensions: &["png", "svg"],
        });
    }
    let inputs: Vec<&Path> = args.file.as_deref().into_iter().collect();
    check_outputs(&inputs, &outputs)?;
    let (scene, field) = super::open(args.file.as_deref())?;
    let paths = match (&args.branch, &args.path) {
        (Some(b), _) => vec![vec![branch_by_name(&scene, b)?]],
        (None, Some(names)) => vec![path_by_names(&scene, names)?],
        (None, None) => root_to_leaf_paths(&scene),
    };
    let selected = args.branch.is_some() || args.path.is_some();
    let ids: Option<Vec<usize>> = selected.then(|| paths.concat());
    let areas = measure(&scene, &field, ids.as_deref(), args.step)?;
    if let Some(path) = &args.csv {
        let text = csv(&areas);
        if path.as_os_str() == "-" {
            print!("{text}");
        } else {
            write_atomically(path, text.as_bytes())
                .with_context(|| format!("{}: cannot write", path.display()))?;
            eprintln!("wrote {}", path.display());
        }
    }
    if let Some(path) = &args.plot {
        let lesions: Vec<Vec<Lesion>> = areas
            .iter()
            .map(|a| a.lesions.iter().map(|l| l.lesion).collect())
            .collect();
        let length = |b: usize| {
            areas
                .iter()
                .find(|a| a.curve.branch == b)
                .map_or(0.0, |a| a.curve.length)
        };
        let mut plotted = Vec::new();
        for branches in &paths {
            let spans = path_spans(&scene, branches, length)?;
            let path = PlotPath::along(&spans, |b| {
                let i = areas.iter().position(|a| a.curve.branch == b)?;
                Some((&areas[i].curve, &lesions[i][..], areas[i].trend))
            })
            .context("a path's branch was not measured")?;
            plotted.push(path);
        }
        plot_area(&scene.name, &plotted, path)?;
        eprintln!("wrote {}", path.display());
    }
    let to_stdout = args.csv.as_deref().is_some_and(|p| p.as_os_str() == "-");
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&serde_json::json!({ "branches": areas }))?
        );
    } else if !to_stdout && args.plot.is_none() {
        print!("{}", table(&areas));
    }
    Ok(())
}

/// The branches `--path` names, checked to run each the child of the one before.
fn path_by_names(scene: &Scene, names: &[String]) -> Result<Vec<usize>> {
    let list = names.join(",");
    let path = names
        .iter()
        .map(|n| branch_named(scene, "--path", n.trim()))
        .collect::<Result<Vec<usize>>>()?;
    let describe = |b: usize| format!("{} (branch {b})", scene.branches[b].name);
    for pair in path.windows(2) {
        let (parent, child) = (pair[0], pair[1]);
        if scene.branches[child].parent != Some(parent) {
            let actual = scene.branches[child]
                .parent
                .map_or("it is a root".to_owned(), |p| {
                    format!("its parent is {}", describe(p))
                });
            bail!(
                "--path {list}: {} is not a child of {}; {actual}. A path runs root first, \
                 each branch the child of the one before",
                describe(child),
                describe(parent)
            );
        }
    }
    Ok(path)
}

/// The CSV's columns: those of 3D Slicer's Cross-Section Analysis table (distance, CE
/// diameter, area, stenosis by area and by CE diameter, junction), with the branch, its name
/// and the sample's world point (the scene's frame, LPS) first.
pub const CSV_HEADER: &str = "branch,name,s,x,y,z,area,ce_diameter,feret_min,feret_max,\
                              area_stenosis,ce_diameter_stenosis,junction";

/// Every valid sample, CSV ([`CSV_HEADER`]). The stenoses are relative to the branch's
/// healthy trend (negative where the lumen is wider), empty without one; a name is quoted
/// as RFC 4180 quotes it.
fn csv(areas: &[BranchArea]) -> String {
    let mut out = format!("{CSV_HEADER}\n");
    for a in areas {
        let name = format!("\"{}\"", a.curve.name.replace('"', "\"\""));
        for p in a.curve.samples.iter().filter(|p| p.valid) {
            let (by_area, by_diameter) = a.trend.map_or((String::new(), String::new()), |t| {
                let d = t.diameter(p.s);
                let reference_area = std::f64::consts::FRAC_PI_4 * d * d;
                (
                    format!("{}", 1.0 - p.area / reference_area),
                    format!("{}", 1.0 - p.ce_diameter / d),
                )
            });
            let [x, y, z] = p.point;
            let _ = writeln!(
                out,
                "{},{name},{},{x},{y},{z},{},{},{},{},{by_area},{by_diameter},{}",
                a.curve.branch,
                p.s,
                p.area,
                p.ce_diameter,
                p.feret_min,
                p.feret_max,
                u8::from(p.junction)
            );
        }
    }
    out
}

/// Spacing of the terminal table's rows, mm; the CSV has every sample.
const TABLE_STEP: f64 = 1.0;

/// The terminal report: per branch a summary, a row per TABLE_STEP mm, and the lesions.
pub fn table(areas: &[BranchArea]) -> String {
    let mut out = String::new();
    for a in areas {
        let c = &a.curve;
        let used: Vec<_> = c
            .samples
            .iter()
            .filter(|p| p.valid && !p.junction)
            .collect();
        let range = |f: fn(&&angioscope::analysis::AreaSample) -> f64| {
            used.iter()
                .map(f)
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                    (lo.min(v), hi.max(v))
                })
        };
        let (amin, amax) = range(|p| p.area);
        let (dmin, dmax) = range(|p| p.ce_diameter);
        let _ = writeln!(
            out,
            "\nbranch {} \"{}\": {:.2} mm, {} samples every {} mm ({} at junctions)",
            c.branch,
            c.name,
            c.length,
            c.samples.len(),
            c.step,
            c.samples.iter().filter(|p| p.junction).count()
        );
        if !used.is_empty() {
            let _ = writeln!(
                out,
                "  away from junctions: area {amin:.2} .. {amax:.2} mm^2, circle-equivalent \
                 diameter {dmin:.2} .. {dmax:.2} mm"
            );
        }
        let _ = writeln!(
            out,
            "  {:>8} {:>10} {:>9} {:>10} {:>10}",
            "s mm", "area mm^2", "d_ce mm", "Feret min", "Feret max"
        );
        let every = (TABLE_STEP / c.step).round().max(1.0) as usize;
        for p in c.samples.iter().step_by(every) {
            let note = if !p.valid {
                format!("  {}", p.status)
            } else if p.junction {
                "  junction".into()
            } else {
                String::new()
            };
            let _ = writeln!(
                out,
                "  {:>8.2} {:>10.3} {:>9.3} {:>10.3} {:>10.3}{note}",
                p.s, p.area, p.ce_diameter, p.feret_min, p.feret_max
            );
        }
        if a.lesions.is_empty() {
            let _ = writeln!(out, "  no lesions");
        }
        for l in &a.lesions {
            let _ = writeln!(out, "  {}", describe(&l.lesion));
        }
    }
    out
}

/// One line a clinician reads: kind, position, extent, severity.
pub fn describe(l: &Lesion) -> String {
    let place = format!("at s = {:.2} mm ({:.2} .. {:.2})", l.s, l.start, l.end);
    match l.kind {
        LesionKind::Stenosis => format!(
            "STENOSIS {place}: area {:.2} mm^2 against {:.2} mm^2 healthy: {:.1}% area, {:.1}% \
             diameter stenosis",
            l.area,
            l.area_ref,
            100.0 * l.area_stenosis,
            100.0 * l.diameter_stenosis
        ),
        LesionKind::Dilation | LesionKind::Aneurysm => format!(
            "{} {place}: area {:.2} mm^2 against {:.2} mm^2 healthy: diameter +{:.1}%",
            if l.kind == LesionKind::Aneurysm {
                "ANEURYSM"
            } else {
                "dilation"
            },
            l.area,
            l.area_ref,
            100.0 * l.dilation
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use angioscope::analysis::paths::leaves_at;

    fn scene(name: &str) -> Scene {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("scenes/{name}.ron"));
        super::super::open(Some(&path)).unwrap().0
    }

    /// The carotid's two paths and the tree's four, root first; children leave the CCA near
    /// its end, and VMTK's aorta branches all start where the root does.
    #[test]
    fn paths_run_root_to_leaf_and_children_leave_where_they_start() {
        let carotid = scene("carotid");
        assert_eq!(root_to_leaf_paths(&carotid), [vec![0, 1], vec![0, 2]]);
        let tree = scene("tree");
        assert_eq!(
            root_to_leaf_paths(&tree),
            [vec![0, 1, 2], vec![0, 1, 3], vec![0, 4, 5], vec![0, 4, 6]]
        );
        let cca = branch_centerline(&carotid, 0).unwrap().length();
        let ica = leaves_at(&carotid, 0, 1).unwrap();
        assert!(ica > 0.8 * cca && ica <= cca, "{ica} of {cca}");
        assert!(leaves_at(&scene("vmtk-aorta"), 0, 1).unwrap() < 1.0);
        assert_eq!(
            path_by_names(&carotid, &["CCA".into(), "2".into()]).unwrap(),
            [0, 2]
        );
        assert!(path_by_names(&carotid, &["ICA".into(), "ECA".into()]).is_err());
    }
}
