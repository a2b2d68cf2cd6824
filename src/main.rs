//! The `angioscope` command line.

mod cli;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    give_drivers_a_runtime_directory();
    let args = cli::Args::parse();
    match cli::run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(1)
        }
    }
}

/// Mesa's Vulkan drivers print "XDG_RUNTIME_DIR is invalid or not set" when the session has
/// no runtime directory (a server, a container, a CI job); where it is missing, angioscope
/// gives them a private one, `$TMPDIR/angioscope-runtime-UID` (mode 0700, made once and kept,
/// like the runtime directory a login would make), so that a clean run prints nothing
/// alarming. One left by another user is not used.
fn give_drivers_a_runtime_directory() {
    #[cfg(target_os = "linux")]
    {
        use std::os::unix::fs::{DirBuilderExt, MetadataExt, PermissionsExt};
        if std::env::var_os("XDG_RUNTIME_DIR").is_some_and(|d| std::path::Path::new(&d).is_dir()) {
            return;
        }
        let Ok(me) = std::fs::metadata("/proc/self").map(|m| m.uid()) else {
            return;
        };
        let dir = std::env::temp_dir().join(format!("angioscope-runtime-{me}"));
        // It may exist from an earlier run; whose it is and its mode are checked below.
        let _ = std::fs::DirBuilder::new().mode(0o700).create(&dir);
        let ours = std::fs::symlink_metadata(&dir)
            .is_ok_and(|m| m.is_dir() && m.uid() == me && m.permissions().mode() & 0o777 == 0o700);
        if ours {
            // SAFETY: nothing else runs yet: main calls this first, before any thread starts.
            unsafe { std::env::set_var("XDG_RUNTIME_DIR", &dir) };
        }
    }
}
