//! Plain-text tables for the terminal: columns padded to their widest cell.

/// A table with a header row; cells are strings, numbers right-aligned.
pub struct Table {
    head: Vec<String>,
    rows: Vec<Vec<String>>,
}

impl Table {
    /// A table of latency percentiles: `what`, periods, p50 … max, misses.
    pub fn percentiles(what: &str) -> Table {
        Table::new(&[
            what, "periods", "p50", "p90", "p99", "p99.9", "max", "misses",
        ])
    }

    pub fn new(head: &[&str]) -> Table {
        Table {
            head: head.iter().map(|s| s.to_string()).collect(),
            rows: Vec::new(),
        }
    }

    pub fn row(&mut self, cells: Vec<String>) {
        self.rows.push(cells);
    }

    pub fn render(&self) -> String {
        let n = self.head.len();
        let mut w = vec![0; n];
        for r in std::iter::once(&self.head).chain(&self.rows) {
            for (i, c) in r.iter().enumerate().take(n) {
                w[i] = w[i].max(c.chars().count());
            }
        }
        let line = |r: &Vec<String>| {
            let cells: Vec<String> = (0..n)
                .map(|i| {
                    let c = r.get(i).map(String::as_str).unwrap_or("");
                    // First column (names) left, the rest (figures) right.
                    if i == 0 {
                        format!("{c:<width$}", width = w[i])
                    } else {
                        format!("{c:>width$}", width = w[i])
                    }
                })
                .collect();
            cells.join("  ").trim_end().to_string()
        };
        let mut out = line(&self.head) + "\n";
        out += &w
            .iter()
            .map(|&k| "-".repeat(k))
            .collect::<Vec<_>>()
            .join("  ");
        out += "\n";
        for r in &self.rows {
            out += &(line(r) + "\n");
        }
        out
    }
}

/// A microsecond figure with sensible precision.
pub fn us(v: f64) -> String {
    if !v.is_finite() {
        "-".into()
    } else if v < 10.0 {
        format!("{v:.2}")
    } else if v < 1000.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.0}")
    }
}

/// A count per second with thousands separators.
pub fn rate(v: f64) -> String {
    if !v.is_finite() {
        return "-".into();
    }
    let s = format!("{:.0}", v);
    let mut out = String::new();
    for (i, ch) in s.chars().enumerate() {
        if i > 0 && (s.len() - i) % 3 == 0 {
            out.push(',');
        }
        out.push(ch);
    }
    out
}
