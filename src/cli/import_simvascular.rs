//! `angioscope import-simvascular PATH.pth... CONTOURS.ctgr... --units mm|cm -o SCENE.ron`:
//! a SIS scene from a SimVascular project's paths and contour groups.

use std::path::{Path, PathBuf};

use angioscope::import::project::{
    GroupFile, ImportOptions, Pairing, PathFile, Units, describe_path, import,
};
use angioscope::io::files::{Output, check_outputs, write_atomically};
use angioscope::io::simvascular::{read_contour_group, read_path};
use angioscope::scene::{parse_scene, write_scene};
use anyhow::{Context, Result, bail};

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum UnitsArg {
    /// Millimetres (projects built on CT or MR images usually are).
    Mm,
    /// Centimetres (SimVascular's demo projects are): multiplied by 10.
    Cm,
}

#[derive(clap::Args)]
pub struct Args {
    /// The project's path files (.pth) and contour-group files (.ctgr), in any order; each
    /// group becomes a branch, in the order the groups are given (parents before children).
    #[arg(required = true, value_name = "FILE")]
    files: Vec<PathBuf>,
    /// The unit the project's coordinates are in (the files do not say): required, since a
    /// wrong guess makes the vessel ten times too large or too small.
    #[arg(long, value_enum)]
    units: UnitsArg,
    /// The scene to write (.ron), in millimetres.
    #[arg(short, long)]
    output: PathBuf,
}

fn has_extension(path: &Path, extension: &str) -> bool {
    path.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case(extension))
}

pub fn run(args: Args) -> Result<()> {
    let inputs: Vec<&Path> = args.files.iter().map(PathBuf::as_path).collect();
    check_outputs(
        &inputs,
        &[Output {
            flag: "-o",
            path: &args.output,
            extensions: &["ron"],
        }],
    )?;
    let units = match args.units {
        UnitsArg::Mm => Units::Millimetres,
        UnitsArg::Cm => Units::Centimetres,
    };
    let mut paths = Vec::new();
    let mut groups = Vec::new();
    for file in &args.files {
        let shown = file.display().to_string();
        if has_extension(file, "pth") {
            let name = file
                .file_stem()
                .map_or_else(String::new, |s| s.to_string_lossy().into_owned());
            let path = read_path(file)?;
            paths.push(PathFile {
                file: shown,
                name,
                path,
            });
        } else if has_extension(file, "ctgr") {
            let group = read_contour_group(file)?;
            groups.push(GroupFile { file: shown, group });
        } else {
            bail!("{shown}: neither a path (.pth) nor a contour group (.ctgr)");
        }
    }
    if groups.is_empty() {
        bail!(
            "no contour group (.ctgr) given: a path alone has no lumen to make sections of; \
             give the groups drawn on it"
        );
    }
    let name = args
        .output
        .file_stem()
        .map_or("simvascular".into(), |s| s.to_string_lossy().into_owned());
    let options = ImportOptions::default();
    let sources: Vec<String> = args.files.iter().map(|f| f.display().to_string()).collect();
    let notes = format!(
        "Imported by `angioscope import-simvascular` from the SimVascular files {} (units {}, \
         scaled by {} to mm). Each contour group a branch, its centreline the spline through \
         its path's path points; each contour a section in the path's frame at its path point \
         (tangent, and the rotation vector as the normal), its points projected onto that \
         plane and the polygon fitted in place as reconstruction fits its contours, so that \
         F = 0 passes through the contour; smoothing {} of the contour's hydraulic radius \
         2A/P, extents halfway to the neighbouring contours, falloff {} of the nearer.",
        sources.join(", "),
        units.symbol(),
        units.scale(),
        options.smoothing,
        options.falloff,
    );
    let imported = import(&paths, &groups, units, &options, &name, notes)?;
    let text = write_scene(&imported.scene);
    let shown = args.output.display().to_string();
    parse_scene(&text, &shown).context("the imported scene does not load")?;
    write_atomically(&args.output, text.as_bytes())
        .with_context(|| format!("cannot write {shown}"))?;
    let scene = &imported.scene;
    eprintln!(
        "{shown}: {} branches, {} sections; units: {} ({})",
        scene.branches.len(),
        scene.section_count(),
        units.symbol(),
        match units {
            Units::Millimetres => "coordinates taken as millimetres",
            Units::Centimetres => "coordinates multiplied by 10 to millimetres",
        }
    );
    for (b, ((branch, report), gf)) in scene
        .branches
        .iter()
        .zip(&imported.branches)
        .zip(&groups)
        .enumerate()
    {
        let on = match report.pairing {
            Pairing::ByName(p) => format!("on {} (by name)", paths[p].file),
            Pairing::ById(p) => format!("on {} (by id)", paths[p].file),
            Pairing::ByOrder(p) => format!(
                "on {} (by order: {} that does not single out one given path)",
                paths[p].file,
                describe_path(&gf.group)
            ),
            Pairing::OwnPathPoints => format!(
                "on its contours' own path points ({}, not among the given paths)",
                describe_path(&gf.group)
            ),
        };
        let parent = match branch.parent {
            Some(p) => format!("child of {p} \"{}\"", scene.branches[p].name),
            None => "a root".into(),
        };
        eprintln!(
            "  {b} {} ({}): {on}; {parent}, {:.1} mm, {} sections, radius {:.2}-{:.2} mm, \
             contours within {:.4} mm of F = 0",
            branch.name,
            gf.file,
            report.length,
            branch.sections.len(),
            report.radius.0,
            report.radius.1,
            report.worst_fit
        );
    }
    for (report, gf) in imported.branches.iter().zip(&groups) {
        for (line, why) in &report.left_out {
            eprintln!("warning: {}:{line}: {why}; left out", gf.file);
        }
    }
    for &p in &imported.unused_paths {
        eprintln!(
            "note: {}: no given contour group is drawn on this path; it adds nothing",
            paths[p].file
        );
    }
    Ok(())
}
