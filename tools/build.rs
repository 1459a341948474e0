//! Compiles the master's logger shim (src/master/logger.c): FMI 2.0's logger callback is a
//! C-variadic function, which Rust stable can call but not define. `cc` picks the target's C
//! compiler (cc for linux64, x86_64-w64-mingw32-gcc for the win64 pendulum-fmu.exe).

fn main() {
    println!("cargo:rerun-if-changed=src/master/logger.c");
    cc::Build::new()
        .file("src/master/logger.c")
        .warnings(true)
        .extra_warnings(true)
        .warnings_into_errors(true)
        .compile("fmi_master_logger");
}
