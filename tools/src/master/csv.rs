//! CSV in the FMI cross-check format: a header row of quoted names, the first column `time`, then
//! one row per communication point, comma-separated, numbers written so that they read back
//! exactly (shortest round-trip representation; Boolean 0/1).
//!
//! Input tables are read in the same format: the first column is time (non-decreasing; a time
//! given twice is a discontinuity), the other columns are named after input variables.

use std::io::Write as _;
use std::path::Path;

/// A result: the column names (without `time`) and one row per communication point.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Table {
    pub names: Vec<String>,
    /// Per column: `true` for a Real column, `false` for Integer/Boolean (written as integers).
    pub real: Vec<bool>,
    pub times: Vec<f64>,
    /// `rows[i][j]`: column `j` at `times[i]`.
    pub rows: Vec<Vec<f64>>,
}

impl Table {
    pub fn new(names: Vec<String>, real: Vec<bool>) -> Table {
        Table {
            names,
            real,
            times: Vec::new(),
            rows: Vec::new(),
        }
    }

    pub fn push(&mut self, time: f64, row: Vec<f64>) {
        self.times.push(time);
        self.rows.push(row);
    }

    /// The column called `name`.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let j = self.names.iter().position(|n| n == name)?;
        Some(self.rows.iter().map(|r| r[j]).collect())
    }

    /// The CSV text.
    pub fn to_csv(&self) -> String {
        let mut out = Vec::new();
        header_line(&mut out, &self.names);
        let mut last = Vec::new();
        for (t, row) in self.times.iter().zip(&self.rows) {
            row_line(&mut out, *t, row, &self.real, &mut last);
        }
        ascii(out)
    }
}

/// Where a run puts its rows as it computes them: a [`Table`] in memory, or a [`CsvWriter`]
/// that streams them out.
pub trait RowSink {
    /// Before the first row: the column names (without `time`) and, per column, whether it is
    /// Real.
    fn columns(&mut self, names: Vec<String>, real: Vec<bool>) -> Result<(), String>;
    /// One communication point.
    fn row(&mut self, time: f64, values: &[f64]) -> Result<(), String>;
}

impl RowSink for Table {
    fn columns(&mut self, names: Vec<String>, real: Vec<bool>) -> Result<(), String> {
        (self.names, self.real) = (names, real);
        Ok(())
    }

    fn row(&mut self, time: f64, values: &[f64]) -> Result<(), String> {
        self.push(time, values.to_vec());
        Ok(())
    }
}

/// Streams the CSV of a run as its rows come (constant memory; a run cut short leaves the rows
/// so far). A reader that goes away (`simulate ... | head`) is not an error of the run:
/// [`CsvWriter::reader_gone`] tells it apart.
///
/// The output is opened at the first row, so a run refused before it computes anything (a bad
/// start value, an FMU that does not initialize) leaves an existing file as it was.
///
/// Hand-written rather than `csv::Writer`: a row is numbers, which never need quoting, and a
/// row of 11 fields (the same ryu text) went out in 750-1200 ns here against 1300-1700 ns with
/// the crate's writer (its per-field quoting scan; a million rows, Dec 2026): some 400 ns more
/// per step, against `simulate`'s own cost of 749 ns/step (BENCHMARKS.md, every output written).
pub struct CsvWriter<W: std::io::Write> {
    out: Option<W>,
    open: Box<dyn FnMut() -> std::io::Result<W>>,
    /// What `out` is, for messages ("stdout", a path).
    what: String,
    real: Vec<bool>,
    last: Vec<LastText>,
    /// The line being written; the header waits here for the first row.
    line: Vec<u8>,
    rows: u64,
    reader_gone: bool,
}

impl<W: std::io::Write> CsvWriter<W> {
    /// `open` gives the output, which should be buffered (a `BufWriter`): a row is one small
    /// write.
    pub fn new(open: impl FnMut() -> std::io::Result<W> + 'static, what: &str) -> CsvWriter<W> {
        CsvWriter {
            out: None,
            open: Box::new(open),
            what: what.to_string(),
            real: Vec::new(),
            last: Vec::new(),
            line: Vec::new(),
            rows: 0,
            reader_gone: false,
        }
    }

    /// True once a write failed because the reading end of a pipe was closed.
    pub fn reader_gone(&self) -> bool {
        self.reader_gone
    }

    /// The rows written so far.
    pub fn rows(&self) -> u64 {
        self.rows
    }

    /// Writes out what is buffered.
    pub fn flush(&mut self) -> Result<(), String> {
        let result = self.out.as_mut().map_or(Ok(()), |out| out.flush());
        self.check(result)
    }

    fn write_line(&mut self) -> Result<(), String> {
        let result = match &mut self.out {
            Some(out) => out.write_all(&self.line),
            None => (self.open)()
                .map_err(|e| std::io::Error::new(e.kind(), format!("cannot open it: {e}")))
                .and_then(|out| self.out.insert(out).write_all(&self.line)),
        };
        self.line.clear();
        self.check(result)
    }

    fn check(&mut self, result: std::io::Result<()>) -> Result<(), String> {
        result.map_err(|e| {
            if e.kind() == std::io::ErrorKind::BrokenPipe {
                self.reader_gone = true;
                format!("the reader of {} went away", self.what)
            } else {
                format!("cannot write to {}: {e}", self.what)
            }
        })
    }
}

impl<W: std::io::Write> RowSink for CsvWriter<W> {
    fn columns(&mut self, names: Vec<String>, real: Vec<bool>) -> Result<(), String> {
        header_line(&mut self.line, &names);
        self.real = real;
        Ok(())
    }

    fn row(&mut self, time: f64, values: &[f64]) -> Result<(), String> {
        row_line(&mut self.line, time, values, &self.real, &mut self.last);
        self.rows += 1;
        self.write_line()
    }
}

/// Appends the header line: `"time"` and the quoted names.
fn header_line(out: &mut Vec<u8>, names: &[String]) {
    out.extend_from_slice(quote("time").as_bytes());
    for name in names {
        out.push(b',');
        out.extend_from_slice(quote(name).as_bytes());
    }
    out.push(b'\n');
}

/// Appends one row: the time and the values (Real columns exactly, the others as integers).
///
/// `last` holds each column's last text: a column that keeps its value from row to row (a
/// parameter, a constant gain: 4 of the closed loop's 10 outputs) is not formatted again.
fn row_line(out: &mut Vec<u8>, time: f64, values: &[f64], real: &[bool], last: &mut Vec<LastText>) {
    push_number(out, time);
    last.resize_with(values.len(), LastText::default);
    for ((j, v), cell) in values.iter().enumerate().zip(last.iter_mut()) {
        out.push(b',');
        if cell.bits != Some(v.to_bits()) {
            cell.bits = Some(v.to_bits());
            cell.text.clear();
            if real.get(j).copied().unwrap_or(true) {
                push_number(&mut cell.text, *v);
            } else {
                let _ = write!(cell.text, "{}", *v as i64);
            }
        }
        out.extend_from_slice(&cell.text);
    }
    out.push(b'\n');
}

/// The text of the value a column had in the last row.
#[derive(Clone, Debug, Default)]
struct LastText {
    bits: Option<u64>,
    text: Vec<u8>,
}

/// The text of what `header_line`, `row_line` and `push_number` wrote (UTF-8: names are
/// copied from Strings, the rest is ASCII).
fn ascii(bytes: Vec<u8>) -> String {
    String::from_utf8(bytes).unwrap_or_else(|e| String::from_utf8_lossy(e.as_bytes()).into_owned())
}

/// A name in double quotes, inner quotes doubled (RFC 4180).
pub fn quote(name: &str) -> String {
    format!("\"{}\"", name.replace('"', "\"\""))
}

/// `v` so that it reads back exactly: plain decimal for moderate magnitudes, else exponent form.
pub fn number(v: f64) -> String {
    let mut out = Vec::new();
    push_number(&mut out, v);
    ascii(out)
}

/// Appends [`number`]`(v)`: Rust's `{v}` for moderate magnitudes, else `{v:e}`.
///
/// Why not `write!`: formatting the numbers was most of `simulate`'s own cost (core's Grisu
/// with its Dragon fallback, through `fmt`). `ryu` finds the same shortest round-trip digits
/// several times faster and lays them out as core does (decimal in the same range
/// 1e-5 <= |v| < 1e16, exponent form `1.5e-7` outside) but for a `.0` after whole numbers. A test
/// compares the two on a million random numbers: they differ only where two shortest strings
/// are equally close (ryu rounds the tie to even, core up), and both read back exactly.
fn push_number(out: &mut Vec<u8>, v: f64) {
    if v == 0.0 || !v.is_finite() {
        let _ = write!(out, "{v}");
        return;
    }
    let mut buffer = ryu::Buffer::new();
    let text = buffer.format_finite(v).as_bytes();
    out.extend_from_slice(text.strip_suffix(b".0").unwrap_or(text));
}

/// The records of a CSV text, each with its line number (from 1), blank lines skipped: the
/// reader of input tables and of sweep CSVs.
///
/// Hand-written rather than the `csv` crate's reader: input tables are often written by hand,
/// as `time, "u"`, and the crate takes a quote after a space for data (the column would be named
/// `"u"`, quotes included); a record here is one line, which every CSV these tools read is.
pub fn records(text: &str) -> Result<Vec<(usize, Vec<String>)>, String> {
    text.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, l)| {
            fields(l)
                .map(|f| (i + 1, f))
                .map_err(|e| format!("line {}: {e}", i + 1))
        })
        .collect()
}

/// Splits one CSV line into fields (double-quoted fields may contain commas and `""`).
fn fields(line: &str) -> Result<Vec<String>, String> {
    let mut out = Vec::new();
    let mut field = String::new();
    let mut chars = line.chars().peekable();
    let mut quoted = false;
    let mut was_quoted = false;
    while let Some(c) = chars.next() {
        if quoted {
            if c == '"' {
                if chars.peek() == Some(&'"') {
                    field.push('"');
                    chars.next();
                } else {
                    quoted = false;
                }
            } else {
                field.push(c);
            }
        } else if c == '"' && field.trim().is_empty() {
            quoted = true;
            was_quoted = true;
            field.clear();
        } else if c == ',' {
            out.push(if was_quoted {
                std::mem::take(&mut field)
            } else {
                std::mem::take(&mut field).trim().to_string()
            });
            was_quoted = false;
        } else {
            field.push(c);
        }
    }
    if quoted {
        return Err("a quoted field is not closed".into());
    }
    out.push(if was_quoted {
        field
    } else {
        field.trim().to_string()
    });
    Ok(out)
}

/// An input table: signals over time.
#[derive(Clone, Debug, PartialEq)]
pub struct InputTable {
    pub names: Vec<String>,
    pub times: Vec<f64>,
    /// `columns[j][i]`: signal `j` at `times[i]`.
    pub columns: Vec<Vec<f64>>,
}

impl InputTable {
    pub fn read(path: &Path) -> Result<InputTable, String> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| format!("cannot read the input file {}: {e}", path.display()))?;
        InputTable::parse(&text).map_err(|e| format!("input file {}: {e}", path.display()))
    }

    pub fn parse(text: &str) -> Result<InputTable, String> {
        let mut lines = records(text)?.into_iter();
        let (_, header) = lines.next().ok_or("the file is empty")?;
        if header.len() < 2 {
            return Err("the header needs a time column and at least one signal".into());
        }
        let names: Vec<String> = header[1..].to_vec();
        let mut times = Vec::new();
        let mut columns = vec![Vec::new(); names.len()];
        for (line, row) in lines {
            if row.len() != header.len() {
                return Err(format!(
                    "line {line}: {} fields, the header has {}",
                    row.len(),
                    header.len()
                ));
            }
            let values: Vec<f64> = row
                .iter()
                .map(|f| {
                    f.parse::<f64>()
                        .ok()
                        .filter(|v| v.is_finite())
                        .ok_or_else(|| format!("line {line}: \"{f}\" is not a finite number"))
                })
                .collect::<Result<_, _>>()?;
            if let Some(&last) = times.last() {
                if values[0] < last {
                    return Err(format!(
                        "line {line}: time {} is before the previous time {last}",
                        values[0]
                    ));
                }
            }
            times.push(values[0]);
            for (j, v) in values[1..].iter().enumerate() {
                columns[j].push(*v);
            }
        }
        if times.is_empty() {
            return Err("the file has a header but no rows".into());
        }
        Ok(InputTable {
            names,
            times,
            columns,
        })
    }

    /// Signal `j` at `time`, as fmpy's `Input.apply(time, after_event=True)`: held before the
    /// first and after the last sample; linear interpolation in between (`continuous`) or the last
    /// sample at or before `time` (`!continuous`); at a discontinuity (a time given twice) the
    /// value after it. Times within a relative 1e-9 count as equal.
    pub fn value(&self, j: usize, time: f64, continuous: bool) -> f64 {
        let t = &self.times;
        let v = &self.columns[j];
        let n = t.len();
        if n < 2 {
            return v[0];
        }
        // The first index with t[i] >= time (numpy's searchsorted, side left).
        let i0 = t.partition_point(|&ti| ti < time);
        if i0 == 0 {
            return v[0];
        }
        if i0 == n {
            return v[n - 1];
        }
        if !continuous {
            let mut i = i0 - 1;
            while i + 1 < n && (t[i + 1] < time || isclose(time, t[i + 1])) {
                i += 1;
            }
            return v[i];
        }
        if isclose(time, t[i0]) && i0 < n - 1 && isclose(t[i0], t[i0 + 1]) {
            let mut i = i0;
            while i < n - 1 && isclose(t[i], t[i + 1]) {
                i += 1;
            }
            return v[i];
        }
        let (a, b) = (i0 - 1, i0);
        let w0 = (t[b] - time) / (t[b] - t[a]);
        let w1 = 1.0 - w0;
        w0 * v[a] + w1 * v[b]
    }
}

/// Python's `math.isclose` with its defaults (relative 1e-9).
pub fn isclose(a: f64, b: f64) -> bool {
    a == b || (a - b).abs() <= 1e-9 * a.abs().max(b.abs())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_quoted_headers_and_exact_numbers() {
        let mut t = Table::new(
            vec!["x".into(), "a\"b".into(), "n".into()],
            vec![true, true, false],
        );
        t.push(0.0, vec![0.1, -2.5e-300, 3.0]);
        t.push(0.01, vec![1e20, 1.0 / 3.0, -4.0]);
        let csv = t.to_csv();
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines[0], r#""time","x","a""b","n""#);
        assert_eq!(lines[1], "0,0.1,-2.5e-300,3");
        let back: Vec<f64> = lines[2].split(',').map(|f| f.parse().unwrap()).collect();
        assert_eq!(back, vec![0.01, 1e20, 1.0 / 3.0, -4.0]);
    }

    /// The reference: the layout `number` had with core's formatting.
    fn with_core_fmt(v: f64) -> String {
        let a = v.abs();
        if v == 0.0 || (1e-5..1e16).contains(&a) || !v.is_finite() {
            format!("{v}")
        } else {
            format!("{v:e}")
        }
    }

    #[test]
    fn numbers_are_written_as_core_formats_them() {
        let mut special = vec![
            0.0,
            -0.0,
            f64::NAN,
            f64::INFINITY,
            -f64::INFINITY,
            1.0,
            -1.0,
        ];
        special.extend([
            0.1,
            1e-5,
            9.99e-6,
            1e16,
            9.999999999999998e15,
            1e20,
            2.5e-300,
        ]);
        special.extend([
            f64::MIN_POSITIVE,
            5e-324,
            f64::MAX,
            123456.0,
            0.000123,
            1.0 / 3.0,
        ]);
        // xorshift64: random bit patterns cover every exponent and mantissa
        let mut state = 0x9E37_79B9_7F4A_7C15u64;
        let random = (0..1_000_000).map(|_| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            f64::from_bits(state)
        });
        // and numbers of the size a simulation writes
        let moderate = (0..100_000).map(|i| (i as f64 * 0.37).sin() * 10f64.powi(i % 12 - 6));
        for v in special.into_iter().chain(random).chain(moderate) {
            let (ours, core) = (number(v), with_core_fmt(v));
            if ours == core {
                continue;
            }
            // Where two shortest digit strings are equally close (a tie in the last digit),
            // ryu rounds to even and core rounds up: both read back exactly.
            let back: f64 = ours.parse().expect("a number");
            assert_eq!(back.to_bits(), v.to_bits(), "{ours} does not read back");
            let mantissa_end = |s: &str| s.find('e').unwrap_or(s.len()) - 1;
            let (a, b) = (mantissa_end(&ours), mantissa_end(&core));
            assert!(
                a == b && ours[..a] == core[..b] && ours[a + 1..] == core[b + 1..],
                "{ours} vs {core}"
            );
        }
    }

    #[test]
    fn reads_inputs_and_interpolates_like_fmpy() {
        let table =
            InputTable::parse("\"time\",\"u\", v\r\n0,0,1\n\n1,2,1\n1,10,0\n2,10,0").unwrap();
        assert_eq!(table.names, vec!["u", "v"]);
        assert_eq!(table.value(0, -1.0, true), 0.0);
        assert_eq!(table.value(0, 0.5, true), 1.0);
        assert_eq!(table.value(0, 1.0, true), 10.0); // after the event
        assert_eq!(table.value(0, 3.0, true), 10.0);
        assert_eq!(table.value(1, 0.99, false), 1.0);
        assert_eq!(table.value(1, 1.0, false), 0.0);
        assert!(InputTable::parse("time,u\n1,2\n0,3\n").is_err());
        assert!(InputTable::parse("time,u\n1,abc\n").is_err());
        assert!(InputTable::parse("time,u\n1\n").is_err());
        assert!(InputTable::parse("").is_err());
        // A space before a quoted name, as people write by hand.
        let spaced = InputTable::parse("time, \"u\"\n0,1\n").unwrap();
        assert_eq!(spaced.names, vec!["u"]);
        let error = InputTable::parse("time,u\n0,1\n\n1,x\n").unwrap_err();
        assert_eq!(error, "line 4: \"x\" is not a finite number");
    }
}
