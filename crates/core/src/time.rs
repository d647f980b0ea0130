//! UTC calendar arithmetic for capture times (milliseconds since the Unix
//! epoch), without a date library: the proleptic Gregorian calendar, no leap
//! seconds, as Python's `datetime` with `timezone.utc` computes it.

/// Days from 1970-01-01 to `year-month-day` (month 1–12, day 1–31), negative
/// before the epoch.
pub fn days_from_civil(year: i64, month: u32, day: u32) -> i64 {
    // Shift the year to start in March so the leap day is the year's last.
    let y = if month <= 2 { year - 1 } else { year };
    let era = y.div_euclid(400);
    let yoe = y - era * 400; // 0..=399
    let m = i64::from(month);
    let doy = (153 * (if m > 2 { m - 3 } else { m + 9 }) + 2) / 5 + i64::from(day) - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy; // 0..=146096
    era * 146_097 + doe - 719_468
}

/// The calendar date `(year, month, day)` of a day number from
/// [`days_from_civil`].
pub fn civil_from_days(days: i64) -> (i64, u32, u32) {
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let month = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    let year = yoe + era * 400 + i64::from(month <= 2);
    (year, month, day)
}

/// Milliseconds at `year-01-01T00:00:00Z`: MIA's `date_filter` threshold
/// when the machine runs in UTC (2017 → 1 483 228 800 000).
pub fn year_start_ms(year: i64) -> i64 {
    days_from_civil(year, 1, 1) * 86_400_000
}

/// ISO 8601 in UTC with whole seconds, `2022-08-16T16:42:46Z` (the format
/// the Graph API documents for `start_captured_at`). Milliseconds are
/// dropped (floored).
pub fn iso8601_utc(ms: i64) -> String {
    let secs = ms.div_euclid(1000);
    let days = secs.div_euclid(86_400);
    let s = secs.rem_euclid(86_400);
    let (y, mo, d) = civil_from_days(days);
    format!(
        "{y:04}-{mo:02}-{d:02}T{:02}:{:02}:{:02}Z",
        s / 3600,
        s / 60 % 60,
        s % 60
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_dates() {
        // MIA's own result: the 2017 threshold in UTC.
        assert_eq!(year_start_ms(2017), 1_483_228_800_000);
        assert_eq!(days_from_civil(1970, 1, 1), 0);
        assert_eq!(days_from_civil(2000, 3, 1), 11_017);
        assert_eq!(civil_from_days(11_016), (2000, 2, 29));
        assert_eq!(civil_from_days(-1), (1969, 12, 31));
        // python: datetime.fromtimestamp(1563721072.184, timezone.utc)
        //   → 2019-07-21 14:57:52.184000+00:00
        assert_eq!(iso8601_utc(1_563_721_072_184), "2019-07-21T14:57:52Z");
        assert_eq!(iso8601_utc(-1), "1969-12-31T23:59:59Z");
        for d in [-800_000i64, -1, 0, 59, 60, 365, 10_000, 2_932_896] {
            let (y, m, dd) = civil_from_days(d);
            assert_eq!(days_from_civil(y, m, dd), d);
        }
    }
}
