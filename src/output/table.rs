//! The CSV files' one writer: the `csv` crate, with its quoting (a field is quoted only where
//! it holds a comma, a quote or a line break, a quote inside doubled) and `\n` line ends.
//! Each table formats its own numbers (`trajectory.csv` to fixed decimals, the study files
//! as the shortest text that reads back the same f64), and hands the writer text.

/// A CSV table built in memory, row by row.
pub struct Table(csv::Writer<Vec<u8>>);

impl Table {
    /// A table with `header` as its first row.
    pub fn new<S: AsRef<[u8]>>(header: impl IntoIterator<Item = S>) -> Table {
        let mut table = Table(
            csv::WriterBuilder::new()
                .terminator(csv::Terminator::Any(b'\n'))
                .from_writer(Vec::new()),
        );
        table.row(header);
        table
    }

    /// Appends one row.
    pub fn row<S: AsRef<[u8]>>(&mut self, fields: impl IntoIterator<Item = S>) {
        self.0
            .write_record(fields)
            .expect("a CSV row written to memory");
    }

    /// The whole table as text.
    pub fn into_text(self) -> String {
        let bytes = self.0.into_inner().expect("a CSV table written to memory");
        String::from_utf8(bytes).expect("CSV fields are UTF-8 text")
    }
}

#[cfg(test)]
mod tests {
    use super::Table;

    /// Quoting where a field needs it, and only there, with `\n` line ends: what the study
    /// files' readers (and a spreadsheet) expect.
    #[test]
    fn fields_are_quoted_where_they_need_it() {
        let mut t = Table::new(["a", "b,c"]);
        t.row(["1", "say \"hi\""]);
        t.row(["", "two\nlines"]);
        assert_eq!(
            t.into_text(),
            "a,\"b,c\"\n1,\"say \"\"hi\"\"\"\n,\"two\nlines\"\n"
        );
    }
}
