//! The physics' transcendental functions come from one module, src/physics/math.rs (the `libm`
//! crate: the same bits on every platform). This test reads the sources of src/physics and
//! src/models and fails on any direct call of a platform function there, `x.sin()` or
//! `f64::sin(x)` alike, outside math.rs and outside the files' `mod tests` (whose references may
//! use the platform's functions: they are then independent of ours).

use std::path::{Path, PathBuf};

/// `f64` methods that are the C library's on some platform (and not exact everywhere).
const PLATFORM_FUNCTIONS: &[&str] = &[
    "sin", "cos", "tan", "sin_cos", "asin", "acos", "atan", "atan2", "sinh", "cosh", "tanh",
    "asinh", "acosh", "atanh", "exp", "exp2", "exp_m1", "ln", "log", "log2", "log10", "ln_1p",
    "powf", "hypot", "cbrt", "mul_add",
];

/// The code of a source file without its comments and without its trailing `mod tests`.
fn code(source: &str) -> String {
    let body = match source.find("#[cfg(test)]\nmod tests") {
        Some(tests) => &source[..tests],
        None => source,
    };
    body.lines()
        .map(|line| line.split("//").next().unwrap_or(""))
        .collect::<Vec<_>>()
        .join("\n")
}

/// `(line, call)` of every direct call of a platform function in `source`.
fn direct_calls(source: &str) -> Vec<(usize, String)> {
    let mut found = Vec::new();
    for (number, line) in code(source).lines().enumerate() {
        for name in PLATFORM_FUNCTIONS {
            let method = format!(".{name}(");
            let path = format!("f64::{name}(");
            if line.contains(&method) || line.contains(&path) {
                found.push((number + 1, line.trim().to_string()));
            }
        }
    }
    found
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())) {
        let path = entry.expect("directory entry").path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

#[test]
fn physics_and_models_call_no_platform_math_function_directly() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    rust_files(&root.join("src/physics"), &mut files);
    rust_files(&root.join("src/models"), &mut files);
    let math = root.join("src/physics/math.rs");
    assert!(files.contains(&math), "src/physics/math.rs is missing");
    assert!(files.len() > 10, "too few sources found: {files:?}");
    let mut offenders = Vec::new();
    for file in files.iter().filter(|f| **f != math) {
        let source = std::fs::read_to_string(file).expect("read source");
        for (line, call) in direct_calls(&source) {
            offenders.push(format!("{}:{line}: {call}", file.display()));
        }
    }
    assert!(
        offenders.is_empty(),
        "call these through crate::physics::math (src/physics/math.rs says why):\n{}",
        offenders.join("\n")
    );
}

#[test]
fn the_scan_finds_direct_calls_and_skips_comments_tests_and_other_types() {
    let source = "fn f(t: f64) -> f64 {\n    t.sin() + f64::powf(t, 2.0) // t.cos()\n}\n\
                  fn g(d: Dual) { Dual::sin_cos(d); math::cos(1.0); x.sqrt(); }\n\
                  #[cfg(test)]\nmod tests {\n    fn r(t: f64) -> f64 { t.cos() }\n}\n";
    let calls = direct_calls(source);
    assert_eq!(calls.len(), 2, "{calls:?}");
    assert!(calls.iter().all(|(line, _)| *line == 2), "{calls:?}");
}
