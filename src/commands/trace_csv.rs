//! Reading a trace CSV of `tacdiff run --trace` back: the columns a plot needs, by name, every
//! problem reported as `FILE:LINE: column NAME: ...`.

use anyhow::Context;
use std::io::BufRead;
use std::path::Path;

/// The numeric columns read, in [`TraceData::values`] order.
pub const COLUMNS: [&str; 20] = [
    "time_s",
    "depth_m",
    "f_ext_x",
    "f_ext_y",
    "f_ext_z",
    "tau_ext_x",
    "tau_ext_y",
    "tau_ext_z",
    "ff_fx",
    "ff_fy",
    "ff_fz",
    "ff_tx",
    "ff_ty",
    "ff_tz",
    "df_fx",
    "df_fy",
    "df_fz",
    "df_tx",
    "df_ty",
    "df_tz",
];

/// One trace, column-wise.
#[derive(Debug, Default)]
pub struct TraceData {
    /// `values[c][row]` for each column of [`COLUMNS`].
    pub values: Vec<Vec<f64>>,
    /// The primitive of each row (`hold` when the executor held).
    pub primitive: Vec<String>,
    /// Its phase: the primitive's sub-phase, or the primitive's name when it reports none.
    pub phase: Vec<String>,
}

impl TraceData {
    /// One column by name (empty for a name not in [`COLUMNS`]).
    pub fn column(&self, name: &str) -> &[f64] {
        COLUMNS.iter().position(|c| *c == name).and_then(|i| self.values.get(i)).map_or(&[], Vec::as_slice)
    }

    /// Rows read.
    pub fn len(&self) -> usize {
        self.primitive.len()
    }
}

/// Reads a trace CSV. Errors name the file, the line (1 is the header) and the column.
pub fn read(path: &Path) -> anyhow::Result<TraceData> {
    let at = |line: usize, msg: String| anyhow::anyhow!("{}:{line}: {msg}", path.display());
    let file = std::fs::File::open(path).with_context(|| path.display().to_string())?;
    let mut lines = std::io::BufReader::new(file).lines();
    let header = match lines.next() {
        Some(Ok(h)) => h,
        Some(Err(e)) => return Err(at(1, e.to_string())),
        None => return Err(at(1, "empty file; expected a trace of `tacdiff run --trace DIR`".into())),
    };
    let names: Vec<&str> = header.trim_end_matches('\r').split(',').collect();
    let find = |name: &str| {
        names.iter().position(|n| *n == name).ok_or_else(|| {
            at(1, format!("no column `{name}` in the header; expected a trace of `tacdiff run --trace DIR`"))
        })
    };
    let numeric: Vec<usize> = COLUMNS.iter().map(|n| find(n)).collect::<Result<_, _>>()?;
    let primitive_at = find("primitive")?;
    let phase_at = find("phase")?;
    let mut data =
        TraceData { values: vec![Vec::new(); numeric.len()], primitive: Vec::new(), phase: Vec::new() };
    for (k, line) in lines.enumerate() {
        let number = k + 2;
        let line = line.map_err(|e| at(number, e.to_string()))?;
        let line = line.trim_end_matches('\r');
        if line.is_empty() {
            continue;
        }
        let fields: Vec<&str> = line.split(',').collect();
        if fields.len() != names.len() {
            return Err(at(number, format!("{} fields, the header has {}", fields.len(), names.len())));
        }
        for (slot, &c) in numeric.iter().enumerate() {
            let v: f64 = fields[c].trim().parse().map_err(|_| {
                at(
                    number,
                    format!("column `{}` (field {}): `{}` is not a number", names[c], c + 1, fields[c]),
                )
            })?;
            data.values[slot].push(v);
        }
        data.primitive.push(fields[primitive_at].to_string());
        data.phase.push(fields[phase_at].to_string());
    }
    if data.len() == 0 {
        return Err(at(2, "no rows after the header".into()));
    }
    let t = data.column("time_s");
    if let Some(i) = t.windows(2).position(|w| w[1].partial_cmp(&w[0]).is_none_or(|o| o.is_lt())) {
        return Err(at(i + 3, format!("column `time_s`: {} after {}: time runs backwards", t[i + 1], t[i])));
    }
    Ok(data)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(name: &str, text: &str) -> std::path::PathBuf {
        let p = std::env::temp_dir().join(format!("tacdiff-trace-csv-{}-{name}", std::process::id()));
        std::fs::write(&p, text).expect("write");
        p
    }

    fn header() -> String {
        let mut h: Vec<&str> = COLUMNS.to_vec();
        h.push("primitive");
        h.push("phase");
        h.join(",")
    }

    #[test]
    fn a_good_trace_reads_by_name_and_a_bad_field_is_located() {
        let row = |t: f64| {
            let mut v: Vec<String> = (0..COLUMNS.len()).map(|i| format!("{}", i as f64 * 0.5)).collect();
            v[0] = format!("{t}");
            v.push("corner_insert".into());
            v.push("push".into());
            v.join(",")
        };
        let p = write("good.csv", &format!("{}\n{}\n{}\n", header(), row(0.0), row(0.001)));
        let d = read(&p).expect("reads");
        assert_eq!(d.len(), 2);
        assert_eq!(d.column("depth_m"), [0.5, 0.5]);
        assert_eq!(d.column("df_tz"), [(COLUMNS.len() - 1) as f64 * 0.5; 2]);
        assert_eq!(d.primitive, ["corner_insert", "corner_insert"]);
        assert_eq!(d.phase, ["push", "push"]);
        let bad = format!("{}\n{}\n{}\n", header(), row(0.0), row(0.001).replacen(",1,", ",x1,", 1));
        let p = write("bad.csv", &bad);
        let e = read(&p).expect_err("a bad field").to_string();
        assert_eq!(e, format!("{}:3: column `f_ext_x` (field 3): `x1` is not a number", p.display()));
        let p = write("short.csv", &format!("{}\n1,2\n", header()));
        assert!(read(&p).expect_err("short").to_string().ends_with(":2: 2 fields, the header has 22"));
        let p = write("nohead.csv", "a,b\n1,2\n");
        assert!(read(&p).expect_err("header").to_string().contains(":1: no column `time_s`"));
    }
}
