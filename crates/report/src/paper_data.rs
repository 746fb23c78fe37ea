//! The paper's published numbers, embedded from `data/paper_tables.json` (transcribed from the
//! paper's Tables 2-7; that file's `source` field says so).

use serde::Deserialize;

/// The JSON text of `data/paper_tables.json`.
pub const PAPER_TABLES_JSON: &str = include_str!("../../../data/paper_tables.json");

/// One entry of Tables 3-5: D_C of one pair, by method.
#[derive(Debug, Clone, Deserialize)]
pub struct PairEntry {
    /// Swarm 1-6.
    pub swarm: u32,
    /// Failure case 1 or 2.
    pub case: u32,
    /// Drone number (1-based).
    pub p: usize,
    /// Drone number (1-based).
    pub q: usize,
    /// TPS, m.
    #[serde(rename = "TPS")]
    pub tps: Option<f64>,
    /// DOA, m.
    #[serde(rename = "DOA")]
    pub doa: Option<f64>,
    /// TOA, m.
    #[serde(rename = "TOA")]
    pub toa: Option<f64>,
}

/// One row of Table 6.
#[derive(Debug, Clone, Deserialize)]
pub struct Table6Row {
    /// Swarm 1-6.
    pub swarm: u32,
    /// Failure case 1 or 2.
    pub case: u32,
    /// TPS, DOA or TOA.
    pub method: String,
    /// D_T, m.
    #[serde(rename = "D_T_m")]
    pub d_t: f64,
    /// KE, J.
    #[serde(rename = "KE_J")]
    pub ke: f64,
    /// E, J.
    #[serde(rename = "E_J")]
    pub e: f64,
}

/// One row of Table 7.
#[derive(Debug, Clone, Deserialize)]
pub struct Table7Row {
    /// Swarm 1-6.
    pub swarm: u32,
    /// Upper limit of lambda, failure case 1.
    pub case1: f64,
    /// Upper limit of lambda, failure case 2.
    pub case2: f64,
}

/// The paper's tables.
#[derive(Debug, Clone, Deserialize)]
pub struct PaperTables {
    /// Where the numbers come from.
    pub source: String,
    /// Tables 3-5.
    #[serde(rename = "table3_5_D_C")]
    pub pairs: Vec<PairEntry>,
    /// Table 6.
    pub table6: Vec<Table6Row>,
    /// Table 7.
    #[serde(rename = "table7_lambda_upper_limit")]
    pub table7: Vec<Table7Row>,
}

impl PaperTables {
    /// The embedded tables.
    pub fn load() -> PaperTables {
        serde_json::from_str(PAPER_TABLES_JSON).expect("data/paper_tables.json is valid (tested)")
    }

    /// Table 6's row for a case and method (`TPS`, `DOA`, `TOA`).
    pub fn table6(&self, swarm: u32, case: u32, method: &str) -> Option<&Table6Row> {
        self.table6
            .iter()
            .find(|r| r.swarm == swarm && r.case == case && r.method == method)
    }

    /// Table 7's limit for a case.
    pub fn lambda_limit(&self, swarm: u32, case: u32) -> Option<f64> {
        self.table7
            .iter()
            .find(|r| r.swarm == swarm)
            .map(|r| if case == 1 { r.case1 } else { r.case2 })
    }

    /// Tables 3-5's entries for a case.
    pub fn pairs(&self, swarm: u32, case: u32) -> impl Iterator<Item = &PairEntry> {
        self.pairs
            .iter()
            .filter(move |e| e.swarm == swarm && e.case == case)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn embedded_tables_parse() {
        let t = PaperTables::load();
        assert_eq!(t.table6.len(), 36);
        assert_eq!(t.table7.len(), 6);
        assert!(t.pairs.len() > 100);
        assert!((t.table6(1, 2, "DOA").unwrap().d_t - 6.3246).abs() < 1e-12);
        assert!((t.lambda_limit(1, 2).unwrap() - 0.4062).abs() < 1e-12);
    }
}
