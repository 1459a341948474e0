//! A check of an FMU's shared library before it is loaded: the sizes its own headers give
//! against the size of the file.
//!
//! Why: the dynamic loader maps the file's segments into memory as its program headers describe
//! them; a file cut short (a truncated download, a full disk while unzipping) maps past its end,
//! and the first access there kills the process with SIGBUS instead of giving an error. Reading
//! the headers first turns that into a message. ELF (Linux) and PE (Windows) are checked; any
//! other format is left to the loader, which reports what it cannot load.

/// `Ok` when every segment and section the headers of `bytes` describe lies within `bytes`.
pub fn check_complete(bytes: &[u8]) -> Result<(), String> {
    if bytes.starts_with(b"\x7fELF") {
        elf_extent(bytes)
    } else if bytes.starts_with(b"MZ") {
        pe_extent(bytes)
    } else {
        return Ok(());
    }
    .and_then(|needed| {
        if needed > bytes.len() as u64 {
            Err(format!(
                "the file is truncated: its headers describe {needed} bytes, it has {}",
                bytes.len()
            ))
        } else {
            Ok(())
        }
    })
}

/// Reads little- or big-endian unsigned integers of 2, 4 or 8 bytes at an offset.
struct Reader<'a> {
    bytes: &'a [u8],
    big_endian: bool,
}

impl Reader<'_> {
    fn uint(&self, at: u64, width: usize) -> Result<u64, String> {
        let start = usize::try_from(at).map_err(|_| "a header offset is out of range")?;
        let field = start
            .checked_add(width)
            .and_then(|end| self.bytes.get(start..end))
            .ok_or_else(|| {
                format!(
                    "the file is truncated: a header at byte {at} lies past its end ({} bytes)",
                    self.bytes.len()
                )
            })?;
        let mut value = 0u64;
        for i in 0..width {
            let b = if self.big_endian {
                field[i]
            } else {
                field[width - 1 - i]
            };
            value = value << 8 | u64::from(b);
        }
        Ok(value)
    }
}

/// The end of a table of `count` entries of `size` bytes at `offset`, or of an entry's data.
fn end_of(offset: u64, count: u64, size: u64) -> Result<u64, String> {
    count
        .checked_mul(size)
        .and_then(|n| n.checked_add(offset))
        .ok_or_else(|| "a header gives an impossible size".to_string())
}

/// The number of bytes an ELF file's headers, segments and sections need.
fn elf_extent(bytes: &[u8]) -> Result<u64, String> {
    let class64 = match bytes.get(4) {
        Some(1) => false,
        Some(2) => true,
        _ => return Err("the ELF header is damaged (unknown class)".into()),
    };
    let r = Reader {
        bytes,
        big_endian: bytes.get(5) == Some(&2),
    };
    // Field offsets: the ELF specification's Elf32_/Elf64_Ehdr, _Phdr and _Shdr.
    let (phoff, shoff, sizes) = if class64 {
        (r.uint(0x20, 8)?, r.uint(0x28, 8)?, 0x36)
    } else {
        (r.uint(0x1C, 4)?, r.uint(0x20, 4)?, 0x2A)
    };
    let (phentsize, phnum) = (r.uint(sizes, 2)?, r.uint(sizes + 2, 2)?);
    let (shentsize, shnum) = (r.uint(sizes + 4, 2)?, r.uint(sizes + 6, 2)?);
    let mut needed = end_of(phoff, phnum, phentsize)?.max(end_of(shoff, shnum, shentsize)?);
    for i in 0..phnum {
        let ph = phoff + i * phentsize;
        let (offset, filesz) = if class64 {
            (r.uint(ph + 8, 8)?, r.uint(ph + 0x20, 8)?)
        } else {
            (r.uint(ph + 4, 4)?, r.uint(ph + 0x10, 4)?)
        };
        needed = needed.max(end_of(offset, 1, filesz)?);
    }
    const SHT_NOBITS: u64 = 8; // .bss: takes no room in the file
    for i in 0..shnum {
        let sh = shoff + i * shentsize;
        if r.uint(sh + 4, 4)? == SHT_NOBITS {
            continue;
        }
        let (offset, size) = if class64 {
            (r.uint(sh + 0x18, 8)?, r.uint(sh + 0x20, 8)?)
        } else {
            (r.uint(sh + 0x10, 4)?, r.uint(sh + 0x14, 4)?)
        };
        needed = needed.max(end_of(offset, 1, size)?);
    }
    Ok(needed)
}

/// The number of bytes a PE file's headers and sections need.
fn pe_extent(bytes: &[u8]) -> Result<u64, String> {
    let r = Reader {
        bytes,
        big_endian: false,
    };
    let pe = r.uint(0x3C, 4)?;
    if r.uint(pe, 4)? != 0x0000_4550 {
        return Err("the PE header is damaged (no PE signature)".into());
    }
    let sections = r.uint(pe + 6, 2)?;
    let table = pe + 24 + r.uint(pe + 20, 2)?;
    let mut needed = end_of(table, sections, 40)?;
    for i in 0..sections {
        let s = table + i * 40;
        needed = needed.max(end_of(r.uint(s + 20, 4)?, 1, r.uint(s + 16, 4)?)?);
    }
    Ok(needed)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// This test binary itself: a complete ELF file on Linux.
    fn own_binary() -> Vec<u8> {
        std::fs::read(std::env::current_exe().expect("exe")).expect("read")
    }

    #[test]
    #[cfg(target_os = "linux")]
    fn a_complete_elf_file_passes_and_any_cut_of_it_fails() {
        let bytes = own_binary();
        check_complete(&bytes).expect("complete");
        for keep in [bytes.len() - 1, bytes.len() / 2, 100, 10] {
            let err = check_complete(&bytes[..keep]).expect_err("truncated");
            assert!(err.contains("truncated"), "{keep}: {err}");
        }
    }

    #[test]
    fn a_pe_file_is_measured_by_its_section_table() {
        // A minimal PE: DOS header pointing at 0x40, signature, COFF header with one section
        // (no optional header) whose raw data is bytes 0x100..0x180.
        let mut pe = vec![0u8; 0x180];
        pe[..2].copy_from_slice(b"MZ");
        pe[0x3C] = 0x40;
        pe[0x40..0x44].copy_from_slice(b"PE\0\0");
        pe[0x46] = 1; // NumberOfSections
        let section = 0x40 + 24;
        pe[section + 16] = 0x80; // SizeOfRawData
        pe[section + 21] = 0x01; // PointerToRawData = 0x100
        check_complete(&pe).expect("complete");
        let err = check_complete(&pe[..0x17F]).expect_err("cut");
        assert!(err.contains("describe 384 bytes, it has 383"), "{err}");
    }

    #[test]
    fn other_formats_are_left_to_the_loader() {
        assert!(check_complete(b"\xcf\xfa\xed\xfe rest of a Mach-O").is_ok());
    }
}
