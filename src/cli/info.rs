//! `angioscope info FILE [--json]`, and the no-argument summary of the default scene.

use std::path::PathBuf;

use angioscope::geometry::Centerline;
use anyhow::Result;
use glam::DVec3;
use serde::Serialize;

#[derive(clap::Args)]
pub struct Args {
    /// Scene file (.ron).
    file: Option<PathBuf>,
    /// Print the summary as JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Serialize)]
struct BranchInfo {
    index: usize,
    name: String,
    parent: Option<usize>,
    sections: usize,
    /// Arc length of the centreline, mm.
    length: f64,
    /// Least and largest cross-section area away from junctions, mm^2, sampled every
    /// INFO_STEP mm; `None` where no sample is valid.
    area_range: Option<(f64, f64)>,
}

/// Sample spacing of the area range `info` reports, mm.
const INFO_STEP: f64 = 0.5;

#[derive(Serialize)]
struct Info {
    file: String,
    name: String,
    branches: Vec<BranchInfo>,
    sections: usize,
    /// World box of the field's support, mm.
    bounds_min: [f64; 3],
    bounds_max: [f64; 3],
}

pub fn run(args: Args) -> Result<()> {
    let (scene, field) = super::open(args.file.as_deref())?;
    let areas = super::area::measure(&scene, &field, None, INFO_STEP)?;
    let branches: Vec<BranchInfo> = scene
        .branches
        .iter()
        .zip(&areas)
        .enumerate()
        .map(|(index, (b, area))| {
            let points: Vec<DVec3> = b.centerline.iter().map(|&p| p.into()).collect();
            BranchInfo {
                index,
                name: b.name.clone(),
                parent: b.parent,
                sections: b.sections.len(),
                length: Centerline::new(&points).map_or(0.0, |c| c.length()),
                area_range: area
                    .curve
                    .samples
                    .iter()
                    .filter(|p| p.valid && !p.junction)
                    .map(|p| p.area)
                    .fold(None, |r, a| match r {
                        None => Some((a, a)),
                        Some((lo, hi)) => Some((a.min(lo), a.max(hi))),
                    }),
            }
        })
        .collect();
    let bounds = field.bounds();
    let info = Info {
        file: super::scene_name(args.file.as_deref()),
        name: scene.name.clone(),
        sections: branches.iter().map(|b| b.sections).sum(),
        branches,
        bounds_min: bounds.min.into(),
        bounds_max: bounds.max.into(),
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&info)?);
        return Ok(());
    }
    println!("{}: {}", info.file, info.name);
    println!(
        "{} branches, {} sections; bounds ({:.1}, {:.1}, {:.1}) .. ({:.1}, {:.1}, {:.1}) mm",
        info.branches.len(),
        info.sections,
        info.bounds_min[0],
        info.bounds_min[1],
        info.bounds_min[2],
        info.bounds_max[0],
        info.bounds_max[1],
        info.bounds_max[2]
    );
    println!(
        "{:>3}  {:<16} {:>6} {:>8} {:>10}  area mm^2 (away from junctions)",
        "#", "branch", "parent", "sections", "length mm"
    );
    for b in &info.branches {
        let parent = b.parent.map_or("-".into(), |p| p.to_string());
        let range = b
            .area_range
            .map_or("-".into(), |(lo, hi)| format!("{lo:.2} .. {hi:.2}"));
        println!(
            "{:>3}  {:<16} {:>6} {:>8} {:>10.2}  {range}",
            b.index, b.name, parent, b.sections, b.length
        );
    }
    Ok(())
}
