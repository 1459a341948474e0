//! `package::elf::version_needs` (what `export` checks before it ships a linux64 binary) against
//! binutils' reading of the same file (`objdump -p`, "Version References").

#[path = "../../tests/common/mod.rs"]
mod common;

use pendulum_fmu_tools::package::elf;
use std::process::Command;

fn objdump_version_references(path: &std::path::Path) -> Vec<String> {
    let out = Command::new("objdump")
        .arg("-p")
        .arg(path)
        .output()
        .expect("objdump (binutils) is needed by this test");
    assert!(out.status.success(), "objdump -p {} failed", path.display());
    let text = String::from_utf8_lossy(&out.stdout);
    let (_, references) = text
        .split_once("Version References:")
        .expect("objdump lists version references");
    // Lines like "    0x09691a75 0x00 02 GLIBC_2.2.5" under "  required from libc.so.6:".
    let mut names: Vec<String> = references
        .lines()
        .filter_map(|l| l.trim().strip_prefix("0x").map(|_| l))
        .filter_map(|l| l.split_whitespace().nth(3).map(String::from))
        .collect();
    names.sort();
    names
}

#[test]
fn version_needs_of_the_cdylib_are_those_objdump_reads() {
    let library = common::library_path();
    let bytes = std::fs::read(&library).expect("read the cdylib");
    let mut ours = elf::version_needs(&bytes).expect("parse the cdylib");
    ours.sort();
    let theirs = objdump_version_references(&library);
    assert!(!theirs.is_empty(), "objdump found no version references");
    assert_eq!(ours, theirs);
    let newest = elf::newest_glibc(&ours).expect("a glibc need");
    let objdump_newest = theirs
        .iter()
        .filter_map(|n| elf::GlibcVersion::parse(n))
        .max();
    assert_eq!(Some(newest), objdump_newest);
}
