//! A pipeline run: the stages in order, sequential as MIA's default or
//! masked side by side, and the yield of every stage in MIA's log wording.

use std::fmt;

use super::columns::Columns;
use super::functions::FilterFn;

/// One stage of a pipeline: a function and an optional label.
#[derive(Debug, Clone, PartialEq)]
pub struct Filter {
    /// The function and its arguments.
    pub function: FilterFn,
    /// The YAML `name`, e.g. `camera_model_filter`.
    pub name: Option<String>,
}

impl fmt::Display for Filter {
    /// `function[:name]`, as MIA logs it.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.function.function_name())?;
        if let Some(n) = &self.name {
            write!(f, ":{n}")?;
        }
        Ok(())
    }
}

/// How one stage changed the count.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StageYield {
    /// `function[:name]`.
    pub filter: String,
    /// Records the stage looked at.
    pub input: usize,
    /// Records it kept.
    pub kept: usize,
}

/// The yield of a pipeline run.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FilterReport {
    /// The pipeline's name.
    pub pipeline: String,
    /// Records in.
    pub input: usize,
    /// Records out.
    pub kept: usize,
    /// Per stage, in order (a sequential run stops after the first stage
    /// that leaves nothing).
    pub stages: Vec<StageYield>,
    /// Whether a sequential run stopped early because nothing was left.
    pub stopped_early: bool,
}

impl fmt::Display for FilterReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let pct = |k: usize, n: usize| {
            if n == 0 {
                0.0
            } else {
                100.0 * k as f64 / n as f64
            }
        };
        for s in &self.stages {
            writeln!(
                f,
                "{} keeps {}/{} ({:.1}%) of the images",
                s.filter,
                s.kept,
                s.input,
                pct(s.kept, s.input)
            )?;
        }
        write!(
            f,
            "Filter Pipeline {} kept {}/{} ({:.1}%)",
            self.pipeline,
            self.kept,
            self.input,
            pct(self.kept, self.input)
        )
    }
}

/// An ordered list of filters.
#[derive(Debug, Clone, PartialEq)]
pub struct Pipeline {
    /// Name (YAML `name`).
    pub name: String,
    /// `true` (MIA's default): each filter sees only what the previous ones
    /// kept, and the run stops once nothing is left. `false`: every filter
    /// sees every record and the masks are ANDed.
    pub sequential: bool,
    /// The stages, in order.
    pub filters: Vec<Filter>,
}

impl Pipeline {
    /// Runs the pipeline over `records` and returns the indices kept (in
    /// input order) with the yield report.
    pub fn apply<R: Columns>(&self, records: &[R]) -> (Vec<usize>, FilterReport) {
        let mut report = FilterReport {
            pipeline: self.name.clone(),
            input: records.len(),
            kept: 0,
            stages: Vec::new(),
            stopped_early: false,
        };
        let mut kept: Vec<usize> = (0..records.len()).collect();
        if self.sequential {
            for f in &self.filters {
                if kept.is_empty() {
                    report.stopped_early = true;
                    break;
                }
                let input = kept.len();
                kept.retain(|&i| f.function.keep(&records[i]));
                report.stages.push(StageYield {
                    filter: f.to_string(),
                    input,
                    kept: kept.len(),
                });
            }
        } else {
            let mut mask = vec![true; records.len()];
            for f in &self.filters {
                let mut n = 0;
                for (i, r) in records.iter().enumerate() {
                    let k = f.function.keep(r);
                    n += usize::from(k);
                    mask[i] &= k;
                }
                report.stages.push(StageYield {
                    filter: f.to_string(),
                    input: records.len(),
                    kept: n,
                });
            }
            kept.retain(|&i| mask[i]);
        }
        report.kept = kept.len();
        (kept, report)
    }

    /// [`Pipeline::apply`], returning references to the kept records.
    pub fn filter<'a, R: Columns>(&self, records: &'a [R]) -> (Vec<&'a R>, FilterReport) {
        let (idx, report) = self.apply(records);
        (idx.into_iter().map(|i| &records[i]).collect(), report)
    }
}
