//! Numbers for people, in messages: six significant digits at most, the
//! round-off of a computed value gone (`1e-4`, not `9.999999999999999e-5`),
//! zero as `0` (not `0e0`), in the exponent form of the messages of
//! physical quantities (`4e-7 s`, `2.068e11 Pa`).

/// `x` for a message (see the module docs).
pub fn readable(x: f64) -> String {
    if !x.is_finite() {
        return format!("{x}");
    }
    if x == 0.0 {
        return "0".to_owned();
    }
    // six significant digits: the shortest form of the rounded value
    let rounded: f64 = format!("{x:.5e}").parse().unwrap_or(x);
    format!("{rounded:e}")
}

#[cfg(test)]
mod tests {
    use super::readable;

    #[test]
    fn numbers_are_rounded_for_people() {
        assert_eq!(readable(9.999999999999999e-5), "1e-4");
        assert_eq!(readable(0.0), "0");
        assert_eq!(readable(-0.0), "0");
        assert_eq!(readable(0.1 + 0.2), "3e-1");
        assert_eq!(readable(0.006), "6e-3");
        assert_eq!(readable(206800.0), "2.068e5");
        assert_eq!(readable(2.068e11), "2.068e11");
        assert_eq!(readable(4e-7), "4e-7");
        assert_eq!(readable(-1.2345678e-9), "-1.23457e-9");
        assert_eq!(readable(1e6), "1e6");
        assert_eq!(readable(f64::INFINITY), "inf");
    }
}
