//! The memory budget for inputs: one limit that every reader checks what a file asks for
//! against before it allocates or inflates anything, so that a small file that declares a huge
//! grid (a "zip bomb") is refused with what it would need instead of exhausting the machine.
//!
//! The budget is half of the machine's memory unless set (`angioscope --max-memory SIZE`).

use std::sync::atomic::{AtomicU64, Ordering};

/// The budget set by [`set_budget`], or 0 for the default.
static BUDGET: AtomicU64 = AtomicU64::new(0);

/// The most bytes zlib or gzip inflates one compressed byte into (deflate's longest matches:
/// 258 bytes from a code of 2 bits, about 1032 to 1). Compressed data that declares more than
/// this many times its size is truncated or forged.
pub const MAX_INFLATION: u64 = 1032;

/// Why an input was refused for its size.
#[derive(Debug, thiserror::Error)]
#[error(
    "{what} needs {}, more than the memory budget of {} (half the machine's memory; \
     raise it with --max-memory)",
    size(*.needs),
    size(*.budget)
)]
pub struct OverBudget {
    pub what: String,
    pub needs: u64,
    pub budget: u64,
}

/// Sets the budget, bytes (0 restores the default).
pub fn set_budget(bytes: u64) {
    BUDGET.store(bytes, Ordering::Relaxed);
}

/// The budget in force, bytes.
pub fn budget() -> u64 {
    match BUDGET.load(Ordering::Relaxed) {
        0 => default_budget(),
        set => set,
    }
}

/// Half the machine's memory (`MemTotal` of `/proc/meminfo`), or 4 GiB where that cannot be
/// read.
pub fn default_budget() -> u64 {
    let total = std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|text| {
            let line = text.lines().find(|l| l.starts_with("MemTotal:"))?;
            let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
            kib.checked_mul(1024)
        });
    total.map_or(4 << 30, |bytes| bytes / 2)
}

/// Refuses `needs` bytes for `what` (a phrase: "the volume's 1024x1024x2048 voxels") when they
/// exceed the budget.
pub fn ensure(what: impl Into<String>, needs: u64) -> Result<(), OverBudget> {
    let budget = budget();
    if needs <= budget {
        Ok(())
    } else {
        Err(OverBudget {
            what: what.into(),
            needs,
            budget,
        })
    }
}

/// `bytes` in short form: `812 bytes`, `3.4 MiB`, `8.0 GiB`.
pub fn size(bytes: u64) -> String {
    const UNITS: [&str; 5] = ["KiB", "MiB", "GiB", "TiB", "PiB"];
    if bytes < 1024 {
        return format!("{bytes} bytes");
    }
    let mut value = bytes as f64 / 1024.0;
    let mut unit = 0;
    while value >= 1024.0 && unit + 1 < UNITS.len() {
        value /= 1024.0;
        unit += 1;
    }
    format!("{value:.1} {}", UNITS[unit])
}

/// A size as written on the command line: bytes, or with a unit `K`, `M`, `G`, `T` (powers
/// of 1024; `KiB`, `MB` and the like are read the same way). Zero and fractions of a byte are
/// refused.
pub fn parse_size(text: &str) -> Result<u64, String> {
    let t = text.trim();
    let split = t
        .find(|c: char| !(c.is_ascii_digit() || c == '.'))
        .unwrap_or(t.len());
    let (number, unit) = t.split_at(split);
    let scale: u64 = match unit
        .trim()
        .to_ascii_lowercase()
        .trim_end_matches("ib")
        .trim_end_matches('b')
    {
        "" => 1,
        "k" => 1 << 10,
        "m" => 1 << 20,
        "g" => 1 << 30,
        "t" => 1 << 40,
        _ => return Err(format!("'{text}': the unit must be K, M, G or T (e.g. 4G)")),
    };
    let value: f64 = number
        .parse()
        .map_err(|_| format!("'{text}' is not a size (e.g. 4G, 512M)"))?;
    let bytes = value * scale as f64;
    if !(bytes >= 1.0 && bytes < u64::MAX as f64) {
        return Err(format!("'{text}' is not a positive size"));
    }
    Ok(bytes as u64)
}
