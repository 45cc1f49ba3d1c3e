//! What every test of the `sim` binary needs: the binary and its output as text. The real WOMD
//! fixtures come from [`fixtures::womd`] (a test without them is skipped, or fails in CI).

use std::process::{Command, Output};

/// `sim ARGS`, run to the end.
pub fn sim(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_sim"))
        // Tests leave the user's case cache alone (shard.rs tests the cache in its folder).
        .env("TIPSIM_CACHE_DIR", "")
        .args(args)
        .output()
        .expect("run sim")
}

/// Output bytes as text.
pub fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// The Python named by the variable `var` (else `python3`) when it imports `modules`; else
/// `None` after saying why in one line (the test is skipped), except under `CI`, where it
/// fails, with `hint` (how CI provides it).
pub fn python_with(var: &str, modules: &str, hint: &str) -> Option<String> {
    let python = std::env::var(var).unwrap_or_else(|_| "python3".into());
    let probe = Command::new(&python)
        .args(["-c", &format!("import {modules}")])
        .output();
    let why = match probe {
        Ok(out) if out.status.success() => return Some(python),
        Ok(out) => format!(
            "{python} cannot import {modules} ({})",
            text(&out.stderr).lines().last().unwrap_or("")
        ),
        Err(e) => format!("no {python}: {e}"),
    };
    assert!(
        std::env::var_os("CI").is_none(),
        "CI is set, but {why}: {hint}"
    );
    eprintln!("skipped: {why} (set {var} to a Python that can: {hint})");
    None
}

/// The built-in predictors as `sim run` arguments: they need no training.
pub const BUILT_IN: [&str; 6] = [
    "--predictor",
    "log",
    "--predictor",
    "blind",
    "--predictor",
    "cv",
];

/// The job-array variables a shard reads (`sim run --shard`'s fallback), for a test to clear.
pub const JOB_ARRAY_VARS: [&str; 5] = [
    "SLURM_ARRAY_TASK_ID",
    "SLURM_ARRAY_TASK_MIN",
    "SLURM_ARRAY_TASK_COUNT",
    "JOB_COMPLETION_INDEX",
    "TIPSIM_SHARD_COUNT",
];

/// The names and bytes of the checkpoints in `dir/models`, by name.
pub fn checkpoints(dir: &std::path::Path) -> Vec<(String, Vec<u8>)> {
    let mut found: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir.join("models"))
        .expect("a models folder")
        .map(|e| e.expect("a folder entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == "safetensors"))
        .map(|p| {
            let name = p
                .file_name()
                .unwrap_or_default()
                .to_string_lossy()
                .into_owned();
            (name, std::fs::read(&p).expect("a checkpoint"))
        })
        .collect();
    found.sort();
    found
}
