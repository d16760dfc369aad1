//! The CSV that `ancf-shell run --out` writes (the `csv` crate): a `time,<outputs>` header and
//! one row per step, output interval or static load increment.
//!
//! Numbers are written with `{:e}`, the shortest representation that parses back to the same
//! double: the FMU tests compare these rows with an FMU's outputs to the last bit, and the times
//! are the communication points `k * interval` that a master reproduces exactly.

use std::io::Write;

/// Writes `time,<names>` and the rows as CSV into `out`.
pub fn write_csv<W: Write>(out: W, names: &[String], rows: &[(f64, Vec<f64>)]) -> csv::Result<()> {
    write_csv_with(out, "time", names, rows)
}

/// Writes `<first>,<names>` and the rows as CSV into `out` (`load_factor` first for an
/// arc-length path).
pub fn write_csv_with<W: Write>(out: W, first: &str, names: &[String], rows: &[(f64, Vec<f64>)]) -> csv::Result<()> {
    let mut w = csv::WriterBuilder::new().terminator(csv::Terminator::Any(b'\n')).from_writer(out);
    w.write_record(std::iter::once(first).chain(names.iter().map(String::as_str)))?;
    for (t, values) in rows {
        w.write_record(std::iter::once(*t).chain(values.iter().copied()).map(|x| format!("{x:e}")))?;
    }
    w.flush()?;
    Ok(())
}

/// The CSV text of [`write_csv`].
pub fn csv_text(names: &[String], rows: &[(f64, Vec<f64>)]) -> String {
    let mut buf = Vec::new();
    write_csv(&mut buf, names, rows).expect("writing CSV into memory");
    String::from_utf8(buf).expect("the CSV is ASCII and the names UTF-8")
}

#[cfg(test)]
mod tests {
    use super::csv_text;

    /// The text the writer must produce: the header, then `{:e}` numbers joined by commas.
    fn expected(names: &[String], rows: &[(f64, Vec<f64>)]) -> String {
        let mut s = format!("time,{}\n", names.join(","));
        for (t, v) in rows {
            let cells: Vec<String> = std::iter::once(*t).chain(v.iter().copied()).map(|x| format!("{x:e}")).collect();
            s.push_str(&cells.join(","));
            s.push('\n');
        }
        s
    }

    #[test]
    fn numbers_are_shortest_round_trip_and_unquoted() {
        let names: Vec<String> = ["tip.x", "tip.y", "tip.z"].map(String::from).to_vec();
        let awkward = [0.1 + 0.2, -0.0, 5e-324, f64::MAX, -1.0 / 3.0, 1e21, 123456789.0, f64::MIN_POSITIVE];
        let rows: Vec<(f64, Vec<f64>)> =
            awkward.chunks(2).enumerate().map(|(k, c)| (k as f64 * 1e-3, vec![c[0], c[1], -c[0]])).collect();
        let text = csv_text(&names, &rows);
        assert_eq!(text, expected(&names, &rows));
        for (line, (t, v)) in text.lines().skip(1).zip(&rows) {
            let back: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
            assert_eq!(back[0].to_bits(), t.to_bits());
            assert!(back[1..].iter().zip(v).all(|(a, b)| a.to_bits() == b.to_bits()));
        }
    }

    #[test]
    fn no_rows_gives_the_header_only() {
        assert_eq!(csv_text(&["a".to_string()], &[]), "time,a\n");
        assert_eq!(csv_text(&[], &[(0.5, vec![])]), "time\n5e-1\n");
    }
}
