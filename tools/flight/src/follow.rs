//! Following a file another process appends lines to (the simulator's `timeseries.csv`):
//! each call returns the lines completed since the last one.

use std::fs::File;
use std::io::{self, Read};
use std::path::PathBuf;

pub struct Follow {
    path: PathBuf,
    file: Option<File>,
    /// The start of a line not finished yet.
    partial: Vec<u8>,
    /// Lines still to skip (the header).
    skip: usize,
}

impl Follow {
    /// Follows `path` (which may not exist yet), skipping its first `skip` lines.
    pub fn new(path: PathBuf, skip: usize) -> Self {
        Self { path, file: None, partial: Vec::new(), skip }
    }

    /// The lines completed since the last call, without their newlines.
    pub fn lines(&mut self) -> io::Result<Vec<String>> {
        if self.file.is_none() {
            match File::open(&self.path) {
                Ok(f) => self.file = Some(f),
                Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(Vec::new()),
                Err(e) => return Err(e),
            }
        }
        let file = self.file.as_mut().expect("opened above");
        file.read_to_end(&mut self.partial)?;
        let Some(end) = self.partial.iter().rposition(|b| *b == b'\n') else { return Ok(Vec::new()) };
        let rest = self.partial.split_off(end + 1);
        let complete = std::mem::replace(&mut self.partial, rest);
        let mut lines = Vec::new();
        for line in String::from_utf8_lossy(&complete).lines() {
            if self.skip > 0 {
                self.skip -= 1;
            } else {
                lines.push(line.to_owned());
            }
        }
        Ok(lines)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    #[test]
    fn only_complete_lines_are_returned() {
        let path = std::env::temp_dir().join(format!("eddy-follow-{}.csv", std::process::id()));
        let mut follow = Follow::new(path.clone(), 1);
        assert!(follow.lines().unwrap().is_empty(), "no file yet");
        let mut f = File::create(&path).unwrap();
        write!(f, "t,x\n0,1\n0.05,").unwrap();
        assert_eq!(follow.lines().unwrap(), ["0,1"]);
        write!(f, "2\n0.1,3").unwrap();
        assert_eq!(follow.lines().unwrap(), ["0.05,2"]);
        assert!(follow.lines().unwrap().is_empty());
        std::fs::remove_file(&path).unwrap();
    }
}
