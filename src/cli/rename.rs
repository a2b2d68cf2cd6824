//! `angioscope rename SCENE KEY=NAME... [-o OUT.ron]`: branches renamed (KEY an index or the
//! current name), the file rewritten atomically with every other byte as it was.

use std::path::PathBuf;

use angioscope::io::files::{Output, check_outputs, write_atomically};
use angioscope::scene::rename_branches;
use anyhow::{Context, Result, bail};

#[derive(clap::Args)]
pub struct Args {
    /// Scene file (.ron).
    file: PathBuf,
    /// Renames, `KEY=NAME`: the branch's index (as `info` lists them) or current name, then
    /// its new name, e.g. `0=aorta 1=left-iliac`.
    #[arg(required = true, value_name = "KEY=NAME")]
    renames: Vec<String>,
    /// Write the renamed scene here instead of rewriting FILE.
    #[arg(short, long)]
    output: Option<PathBuf>,
}

pub fn run(args: Args) -> Result<()> {
    let target = args.output.clone().unwrap_or_else(|| args.file.clone());
    let outputs = [Output {
        flag: "-o",
        path: &target,
        extensions: &["ron"],
    }];
    let inputs = if args.output.is_some() {
        vec![args.file.as_path()]
    } else {
        Vec::new()
    };
    check_outputs(&inputs, &outputs)?;
    let mut renames = Vec::new();
    for pair in &args.renames {
        let Some((key, name)) = pair.split_once('=') else {
            bail!("'{pair}' is not KEY=NAME (a branch's index or name, then its new name)");
        };
        renames.push((key.to_string(), name.to_string()));
    }
    let file = args.file.display().to_string();
    let text = angioscope::io::files::read_text(&args.file, 1)
        .with_context(|| format!("{file}: cannot read"))?;
    let renamed = rename_branches(&text, &file, &renames)?;
    write_atomically(&target, renamed.as_bytes())
        .with_context(|| format!("{}: cannot write", target.display()))?;
    eprintln!(
        "{}: {} renamed",
        target.display(),
        renames
            .iter()
            .map(|(k, n)| format!("{k} -> {n:?}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    Ok(())
}
