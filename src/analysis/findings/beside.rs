//! Another tier's findings beside this one's (#36 item 3): each analysed folder writes
//! its findings as `tables/findings.csv` ([`findings_csv`]), and the report of a tier
//! other than `quick` reads the quick tier's (`../quick/tables/findings.csv`, trusted
//! only as its `SHA256SUMS` vouches for it: [`quick_beside`]) and shows its estimate and
//! verdict in a column of its own, saying where the two verdicts differ.

use super::table::{verdicts, Beside, BesideRow, Row};
use crate::analysis::stats::Verdict;
use std::path::Path;

/// The tier whose findings stand beside the others'.
pub const BESIDE_TIER: &str = "quick";

/// The most bytes a findings table may have: far above its ~20 rows.
const MAX_BYTES: u64 = 1 << 20;

/// The columns of `tables/findings.csv`.
const HEADER: &str = "finding,ours,verdict,why";

/// `tables/findings.csv`: one line per row, its finding, estimate, verdict (after
/// Holm, as in the table) and, where not testable, why; fields quoted as RFC 4180 asks.
pub fn findings_csv(rows: &[Row]) -> String {
    let mut out = format!("{HEADER}\n");
    for (r, v) in rows.iter().zip(verdicts(rows)) {
        let why = if v == Verdict::NotTestable {
            r.why.as_str()
        } else {
            ""
        };
        let fields = [r.finding.as_str(), &r.ours, v.word(), why].map(quote);
        out.push_str(&fields.join(","));
        out.push('\n');
    }
    out
}

fn quote(s: &str) -> String {
    format!("\"{}\"", s.replace('"', "\"\""))
}

/// Reads a [`findings_csv`] table back: Err names what is wrong with it.
pub fn parse_findings_csv(text: &str, tier: &str) -> Result<Beside, String> {
    let records = csv_records(text)?;
    let mut it = records.into_iter();
    if it.next().map(|h| h.join(",")).as_deref() != Some(HEADER) {
        return Err(format!("its first line is not `{HEADER}`"));
    }
    let mut rows = vec![];
    for (k, f) in it.enumerate() {
        let [finding, ours, verdict, why]: [String; 4] = f
            .try_into()
            .map_err(|f: Vec<String>| format!("line {}: {} fields, not 4", k + 2, f.len()))?;
        rows.push(BesideRow {
            finding,
            ours,
            verdict,
            why,
        });
    }
    Ok(Beside {
        tier: tier.to_string(),
        rows,
    })
}

/// The records of a CSV text (RFC 4180: a field is quoted, with `""` for a quote, or
/// bare up to the next comma or line end).
fn csv_records(text: &str) -> Result<Vec<Vec<String>>, String> {
    let mut records = vec![];
    let mut chars = text.chars().peekable();
    while chars.peek().is_some() {
        let n = records.len() + 1;
        let mut fields = vec![];
        loop {
            let mut field = String::new();
            if chars.peek() == Some(&'"') {
                chars.next();
                loop {
                    match chars.next() {
                        Some('"') if chars.peek() == Some(&'"') => {
                            chars.next();
                            field.push('"');
                        }
                        Some('"') => break,
                        Some(c) => field.push(c),
                        None => return Err(format!("record {n}: a quote is not closed")),
                    }
                }
            } else {
                while let Some(&c) = chars.peek() {
                    if c == ',' || c == '\n' {
                        break;
                    }
                    if c == '"' {
                        return Err(format!("record {n}: a quote inside a bare field"));
                    }
                    field.push(c);
                    chars.next();
                }
            }
            fields.push(field);
            match chars.next() {
                Some(',') => continue,
                Some('\n') | None => break,
                Some(c) => return Err(format!("record {n}: `{c}` after a closing quote")),
            }
        }
        records.push(fields);
    }
    Ok(records)
}

/// The quick tier's findings beside those of the folder `root` (whose tiers are
/// `tiers`), from its sibling folder `quick` (`results/quick` beside `results/full`):
/// None when `root` is that folder, holds the quick tier or has no such sibling; Some(Err)
/// saying why, when the sibling's table is missing or not vouched for by its
/// `SHA256SUMS`.
pub fn quick_beside(root: &Path, tiers: &[String]) -> Option<Result<Beside, String>> {
    if root.file_name() == Some(std::ffi::OsStr::new(BESIDE_TIER)) {
        return None;
    }
    let dir = root.parent()?.join(BESIDE_TIER);
    let meta = std::fs::symlink_metadata(&dir).ok()?;
    if tiers.iter().any(|t| t == BESIDE_TIER) {
        return None;
    }
    if !meta.is_dir() {
        // A link (or anything else) at its name is not followed.
        return Some(Err(format!("`../{BESIDE_TIER}` is not a folder")));
    }
    let read = vouched(&dir, "tables/findings.csv").and_then(|bytes| {
        let text = String::from_utf8(bytes).map_err(|_| "it is not UTF-8".to_string())?;
        parse_findings_csv(&text, BESIDE_TIER)
    });
    Some(read.map_err(|e| format!("`../{BESIDE_TIER}/tables/findings.csv`: {e}")))
}

/// The bytes of `dir/rel`, when `dir/SHA256SUMS` lists it with their hash, it is a
/// regular file reached through no link, and it is at most [`MAX_BYTES`].
fn vouched(dir: &Path, rel: &str) -> Result<Vec<u8>, String> {
    let sums = crate::record::read_sums(dir).map_err(|e| e.to_string())?;
    let hash = sums
        .get(rel)
        .ok_or_else(|| "its folder's SHA256SUMS does not list it".to_string())?;
    if let Some(link) = crate::folder::link_in(dir, rel) {
        return Err(format!("`{link}` is a symbolic link"));
    }
    let bytes = crate::folder::read_regular_at_most(&dir.join(rel), MAX_BYTES)
        .map_err(|e| e.to_string())?;
    if &crate::record::bytes_sha256(&bytes) != hash {
        return Err("its hash is not the one its folder's SHA256SUMS lists".into());
    }
    Ok(bytes)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::findings::{table, Power};
    use crate::analysis::stats::Evidence;

    fn row(finding: &str, ours: &str, p_for: Option<f64>) -> Row {
        Row {
            finding: finding.into(),
            paper: "yes".into(),
            ours: ours.into(),
            test: "t".into(),
            power: Power::Text("—".into()),
            evidence: p_for.map(|f| Evidence {
                for_claim: f,
                against: 1.0,
            }),
            why: if p_for.is_none() {
                "too few runs, \"so\" not".into()
            } else {
                String::new()
            },
        }
    }

    fn rows() -> Vec<Row> {
        vec![
            row("δk(45°), silo", "0.47 d (0.41 – 0.53)", Some(1e-6)),
            row("W rises, \"monotonically\"", "19 steps, 13 up", Some(0.5)),
            row("jam fraction, D ≤ 6 d", "11 of 192", None),
        ]
    }

    /// The table reads back as written: quotes, commas and words whole, the verdicts
    /// Holm's, the reason only where not testable.
    #[test]
    fn findings_csv_reads_back_as_written() {
        let b = parse_findings_csv(&findings_csv(&rows()), "quick").unwrap();
        assert_eq!(b.rows.len(), 3);
        assert_eq!(b.rows[1].finding, "W rises, \"monotonically\"");
        assert_eq!(b.rows[0].ours, "0.47 d (0.41 – 0.53)");
        let v: Vec<&str> = b.rows.iter().map(|r| r.verdict.as_str()).collect();
        assert_eq!(v, ["reproduced", "consistent", "not testable"]);
        assert_eq!(b.rows[2].why, "too few runs, \"so\" not");
        assert!(b.rows[0].why.is_empty());
        for bad in [
            "finding,ours\n",
            "finding,ours,verdict,why\n\"a\",\"b\"\n",
            "finding,ours,verdict,why\n\"a,\"b\",\"c\",\"d\"\n",
            "finding,ours,verdict,why\n\"a\"x,\"b\",\"c\",\"d\"\n",
        ] {
            assert!(parse_findings_csv(bad, "quick").is_err(), "{bad}");
        }
    }

    /// The other tier's column matches rows on the finding, marks a row it lacks, and
    /// the sentence below names every finding whose verdict differs.
    #[test]
    fn the_other_tiers_column_and_its_disagreements() {
        let mine = rows();
        let mut other = parse_findings_csv(&findings_csv(&mine), "quick").unwrap();
        let t = table(&mine, Some(&other), &[]);
        assert!(t.contains("| tier `quick`: ours; verdict |"), "{t}");
        assert!(t.contains("| 0.47 d (0.41 – 0.53); reproduced |"), "{t}");
        assert!(
            t.contains("Every verdict is the same in both tiers."),
            "{t}"
        );
        other.rows[1].verdict = "reproduced".into();
        other.rows.remove(0);
        let t = table(&mine, Some(&other), &[]);
        assert!(t.contains("— (no such row)"), "{t}");
        assert!(
            t.contains("differ on: δk(45°), silo; W rises, \"monotonically\"."),
            "{t}"
        );
        assert!(!table(&mine, None, &[]).contains("tier `quick`"));
    }

    /// The quick tier's table is read from the sibling folder only as its SHA256SUMS
    /// vouches for it, never through a link, and not at all beside the quick tier
    /// itself or where there is no sibling.
    #[test]
    fn the_quick_tiers_table_is_trusted_only_as_vouched() {
        let tmp = tempfile::tempdir().unwrap();
        let (quick, full) = (tmp.path().join("quick"), tmp.path().join("full"));
        let tiers = ["full".to_string()];
        assert_eq!(quick_beside(&full, &tiers), None, "no sibling");
        std::fs::create_dir_all(quick.join("tables")).unwrap();
        let csv = findings_csv(&rows());
        std::fs::write(quick.join("tables/findings.csv"), &csv).unwrap();
        let err = quick_beside(&full, &tiers).unwrap().unwrap_err();
        assert!(err.contains("../quick/tables/findings.csv"), "{err}");
        crate::record::write_sums(&quick, &["tables/findings.csv".into()]).unwrap();
        let b = quick_beside(&full, &tiers).unwrap().unwrap();
        assert_eq!(b.rows.len(), 3);
        assert_eq!(quick_beside(&full, &["quick".to_string()]), None);
        // Changed after its hash was taken: refused.
        std::fs::write(quick.join("tables/findings.csv"), csv.replace("11", "12")).unwrap();
        let err = quick_beside(&full, &tiers).unwrap().unwrap_err();
        assert!(err.contains("hash"), "{err}");
        // A link at the sibling's name is not followed.
        let real = tmp.path().join("elsewhere");
        std::fs::rename(&quick, &real).unwrap();
        std::os::unix::fs::symlink(&real, &quick).unwrap();
        let err = quick_beside(&full, &tiers).unwrap().unwrap_err();
        assert!(err.contains("not a folder"), "{err}");
    }
}
