//! Numbers of the run summary in a form people read.

/// A time (s) or load factor for the summary: the shortest form that reads back to the same
/// double when it is short (`4`, `0.001`, `0.0000001`); otherwise 12 significant digits, in
/// scientific notation outside [1e-4, 1e12) and trailing zeros dropped (`1e-300`,
/// `0.3` for 0.30000000000000004, `1.23456789012e-7`).
pub fn time_text(t: f64) -> String {
    let short = format!("{t}");
    if short.len() <= 12 || !t.is_finite() {
        return short;
    }
    let sci = format!("{t:.11e}");
    let (mantissa, exponent) = sci.split_once('e').unwrap_or((&sci, "0"));
    let mantissa = mantissa.trim_end_matches('0').trim_end_matches('.');
    let exp: i32 = exponent.parse().unwrap_or(0);
    if (-4..12).contains(&exp) {
        // the rounded value in plain notation
        let rounded: f64 = format!("{mantissa}e{exp}").parse().unwrap_or(t);
        let plain = format!("{rounded}");
        if plain.len() <= 16 {
            return plain;
        }
    }
    format!("{mantissa}e{exp}")
}

#[cfg(test)]
mod tests {
    use super::time_text;

    #[test]
    fn short_and_readable() {
        assert_eq!(time_text(4.0), "4");
        assert_eq!(time_text(0.001), "0.001");
        assert_eq!(time_text(1e-300), "1e-300");
        assert_eq!(time_text(1e-7), "0.0000001");
        assert_eq!(time_text(0.30000000000000004), "0.3");
        assert_eq!(time_text(3.9999999999999996), "4");
        assert_eq!(time_text(1.2345678901234567e-7), "1.23456789012e-7");
        assert_eq!(time_text(123456.78901234567), "123456.789012");
        assert_eq!(time_text(6.02214076e23), "6.02214076e23");
        assert_eq!(time_text(-2.5e-250), "-2.5e-250");
        assert_eq!(time_text(f64::NAN), "NaN");
    }
}
