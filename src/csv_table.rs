//! A CSV of measurements as glossa's readers take it (the tracking's
//! recordings, [`crate::track::recording`]; the calibration's datasets,
//! [`crate::calibrate::experiment`]): the first non-blank line is the
//! header, each later non-blank line a row of as many comma-separated
//! fields. What the columns mean, and the form of the errors, are the
//! readers'; this says where each field is, and what is wrong with the
//! table's shape, by line.

/// A fault of the table's shape, at a line (1-based).
#[derive(Clone, Debug, PartialEq)]
pub struct ShapeFault {
    pub line: usize,
    pub message: String,
}

/// The header of a table and its rows still to read.
pub struct Table<'a> {
    /// The header's line, 1-based.
    pub header_line: usize,
    /// The header line as written.
    pub header: &'a str,
    /// The header's column names, trimmed.
    pub columns: Vec<&'a str>,
    lines: Box<dyn Iterator<Item = (usize, &'a str)> + 'a>,
}

/// One row: its line (1-based) and its fields as written (untrimmed, so
/// that [`Row::column_of`] counts characters as an editor does).
pub struct Row<'a> {
    pub line: usize,
    pub fields: Vec<&'a str>,
}

impl Row<'_> {
    /// The 1-based character column where field `i` starts.
    pub fn column_of(&self, i: usize) -> usize {
        self.fields[..i].iter().map(|f| f.len() + 1).sum::<usize>() + 1
    }

    /// Field `i`, trimmed.
    pub fn field(&self, i: usize) -> &str {
        self.fields[i].trim()
    }
}

impl<'a> Table<'a> {
    /// The header of `text`; an empty text is a fault at line 1.
    pub fn read(text: &'a str) -> Result<Table<'a>, ShapeFault> {
        let mut lines = text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty())
            .map(|(i, l)| (i + 1, l));
        let (header_line, header) = lines.next().ok_or_else(|| ShapeFault {
            line: 1,
            message: "the file is empty (it needs a header)".into(),
        })?;
        Ok(Table {
            header_line,
            header,
            columns: header.split(',').map(str::trim).collect(),
            lines: Box::new(lines),
        })
    }
}

impl<'a> Iterator for Table<'a> {
    /// The next row, or the fault of a row whose field count is not the
    /// header's.
    type Item = Result<Row<'a>, ShapeFault>;

    fn next(&mut self) -> Option<Self::Item> {
        let (line, text) = self.lines.next()?;
        let fields: Vec<&str> = text.split(',').collect();
        Some(if fields.len() == self.columns.len() {
            Ok(Row { line, fields })
        } else {
            Err(ShapeFault {
                line,
                message: format!(
                    "{} fields where the header has {}",
                    fields.len(),
                    self.columns.len()
                ),
            })
        })
    }
}

/// A sample's time after the last one's: the message when `t` (s) does
/// not come after `previous`.
pub fn increasing_time(t: f64, previous: Option<f64>) -> Result<(), String> {
    match previous {
        Some(p) if t <= p => Err(format!(
            "time {t} s does not increase (the sample before has {p} s)"
        )),
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_follow_the_header_by_line_blank_lines_skipped() {
        let mut t = Table::read("\n t_s , a\n0, 1\n\n0.1,2,3\n").unwrap();
        assert_eq!((t.header_line, t.columns.clone()), (2, vec!["t_s", "a"]));
        let row = t.next().unwrap().unwrap();
        assert_eq!((row.line, row.field(1), row.column_of(1)), (3, "1", 3));
        let fault = t.next().unwrap().err().unwrap();
        assert_eq!(fault.line, 5);
        assert_eq!(fault.message, "3 fields where the header has 2");
        assert!(t.next().is_none());
        assert_eq!(Table::read(" \n").err().unwrap().line, 1);
    }

    #[test]
    fn time_must_increase() {
        assert!(increasing_time(0.1, None).is_ok());
        assert!(increasing_time(0.1, Some(0.0)).is_ok());
        assert!(increasing_time(0.1, Some(0.1))
            .unwrap_err()
            .contains("does not increase"));
    }
}
