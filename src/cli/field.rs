//! `angioscope field FILE X Y Z [--json]`

use std::path::PathBuf;

use anyhow::{Result, ensure};
use glam::DVec3;

#[derive(clap::Args)]
pub struct Args {
    /// Scene file (.ron).
    file: PathBuf,
    /// World x, mm.
    x: f64,
    /// World y, mm.
    y: f64,
    /// World z, mm.
    z: f64,
    /// Print `{"F": .., "grad": [.., .., ..]}`.
    #[arg(long)]
    json: bool,
}

pub fn run(args: Args) -> Result<()> {
    let p = DVec3::new(args.x, args.y, args.z);
    ensure!(
        p.is_finite(),
        "the point ({}, {}, {}) is not finite",
        args.x,
        args.y,
        args.z
    );
    let (_, field) = super::open(Some(&args.file))?;
    let (f, g) = field.value_grad(p);
    if args.json {
        println!("{}", serde_json::json!({ "F": f, "grad": [g.x, g.y, g.z] }));
    } else {
        let side = if f > 0.0 {
            "inside the lumen"
        } else {
            "outside the lumen"
        };
        println!("F({}, {}, {}) = {f:.12} ({side})", p.x, p.y, p.z);
        println!(
            "grad F = ({:.9}, {:.9}, {:.9}), |grad F| = {:.6} /mm",
            g.x,
            g.y,
            g.z,
            g.length()
        );
    }
    Ok(())
}
