//! The last robot states and commands of a trial, in a ring buffer allocated once, for the
//! post-mortem of a fault: filled on the executor's side of the 1 kHz loop, written out as CSV
//! only after the trial.

use std::fmt::Write;

/// How many ticks are kept (0.5 s at 1 kHz; libfranka's own log keeps 50).
pub(crate) const RECENT_TICKS: usize = 500;
/// Values per row.
const WIDTH: usize = 46;

/// The columns, in row order.
fn header() -> String {
    let mut h = String::from("time_s");
    for (name, unit) in [("q", "rad"), ("dq", "rad_s"), ("tau_j", "nm"), ("tau_j_d", "nm"), ("tau_cmd", "nm")]
    {
        for j in 1..=7 {
            let _ = write!(h, ",{name}{j}_{unit}");
        }
    }
    for c in ["f_ext_x_n", "f_ext_y_n", "f_ext_z_n", "tau_ext_x_nm", "tau_ext_y_nm", "tau_ext_z_nm"] {
        let _ = write!(h, ",{c}");
    }
    h.push_str(",x_m,y_m,z_m,success_rate");
    h
}

/// One row per tick: time; q, dq, tau_J, tau_J_d (what the robot applied), the command this
/// client answered the state with; the external wrench (TCP frame); the TCP position; the
/// robot's command success rate.
pub(crate) struct RecentStates {
    rows: Box<[[f64; WIDTH]; RECENT_TICKS]>,
    /// Rows written since the trial started.
    count: usize,
}

impl RecentStates {
    pub(crate) fn new() -> Self {
        Self { rows: Box::new([[f64::NAN; WIDTH]; RECENT_TICKS]), count: 0 }
    }

    pub(crate) fn clear(&mut self) {
        self.count = 0;
    }

    /// Starts the next row (a new state) and returns it, every value NaN until written.
    pub(crate) fn next_row(&mut self) -> &mut [f64; WIDTH] {
        let row = &mut self.rows[self.count % RECENT_TICKS];
        self.count += 1;
        row.fill(f64::NAN);
        row
    }

    /// The row being written (the last state's), for its command.
    pub(crate) fn current_row(&mut self) -> &mut [f64; WIDTH] {
        &mut self.rows[(self.count + RECENT_TICKS - 1) % RECENT_TICKS]
    }

    /// The kept rows, oldest first, as CSV with a header; a command never sent (the trial ended
    /// on that state) is empty.
    pub(crate) fn csv(&self) -> String {
        let mut out = header();
        out.push('\n');
        let n = self.count.min(RECENT_TICKS);
        for k in self.count - n..self.count {
            let row = &self.rows[k % RECENT_TICKS];
            for (i, v) in row.iter().enumerate() {
                if i > 0 {
                    out.push(',');
                }
                if v.is_finite() {
                    let _ = write!(out, "{v:.6e}");
                }
            }
            out.push('\n');
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keeps_the_last_rows_oldest_first() {
        let mut r = RecentStates::new();
        assert_eq!(r.csv().lines().count(), 1, "a header only");
        for k in 0..RECENT_TICKS + 10 {
            let row = r.next_row();
            row[0] = k as f64 * 0.001;
            if k + 1 < RECENT_TICKS + 10 {
                r.current_row()[29] = k as f64;
            }
        }
        let csv = r.csv();
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines.len(), RECENT_TICKS + 1);
        let cols: Vec<&str> = lines[0].split(',').collect();
        assert_eq!(cols.len(), WIDTH);
        assert_eq!(cols[1], "q1_rad");
        assert_eq!(cols[29], "tau_cmd1_nm");
        assert_eq!(cols[45], "success_rate");
        // The oldest kept is tick 10; the last state has no command (the trial ended on it).
        let first: Vec<&str> = lines[1].split(',').collect();
        assert_eq!(first[0].parse::<f64>().ok(), Some(0.01));
        assert_eq!(first[29].parse::<f64>().ok(), Some(10.0));
        let last: Vec<&str> = lines[RECENT_TICKS].split(',').collect();
        assert_eq!(last[29], "");
    }
}
