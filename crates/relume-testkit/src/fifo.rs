//! A named pipe with a reader, for tests of outputs that must be written into, not replaced.

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// `cat` reading a FIFO that [`reader`] made.
pub struct Reader(Child);

/// Makes a FIFO at `path` with `mkfifo` and starts `cat` reading it.
pub fn reader(path: &Path) -> Reader {
    assert!(Command::new("mkfifo").arg(path).status().unwrap().success(), "mkfifo {}", path.display());
    Reader(Command::new("cat").arg(path).stdout(Stdio::piped()).spawn().unwrap())
}

impl Reader {
    /// What came through the FIFO. A writer that replaced the FIFO never opened it, and its
    /// reader would wait for ever: after 20 s it is stopped, with what it had.
    pub fn read(mut self) -> Vec<u8> {
        let deadline = Instant::now() + Duration::from_secs(20);
        while self.0.try_wait().unwrap().is_none() && Instant::now() < deadline {
            std::thread::sleep(Duration::from_millis(20));
        }
        let _ = self.0.kill();
        self.0.wait_with_output().unwrap().stdout
    }
}
