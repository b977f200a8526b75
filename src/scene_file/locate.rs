//! Finds the line and column of the value at a JSON path (`shapes[3].material`) in a document's text, so
//! errors found after parsing (an unknown material name, a missing file) still point into the file. A small
//! scanner over already-valid JSON; it returns None rather than guess.

enum Seg {
    Key(String),
    Index(usize),
}

fn parse_path(path: &str) -> Option<Vec<Seg>> {
    let mut segs = Vec::new();
    let b = path.as_bytes();
    let mut i = 0;
    while i < b.len() {
        match b[i] {
            b'.' => i += 1,
            b'[' => {
                let end = path[i..].find(']')? + i;
                segs.push(Seg::Index(path[i + 1..end].parse().ok()?));
                i = end + 1;
            }
            _ => {
                let end = path[i..].find(['.', '[']).map_or(b.len(), |e| e + i);
                segs.push(Seg::Key(path[i..end].to_string()));
                i = end;
            }
        }
    }
    Some(segs)
}

struct Scan<'a> {
    b: &'a [u8],
    i: usize,
}

impl Scan<'_> {
    fn ws(&mut self) {
        while self.i < self.b.len() && self.b[self.i].is_ascii_whitespace() {
            self.i += 1;
        }
    }

    fn string(&mut self) -> Option<String> {
        if self.b.get(self.i) != Some(&b'"') {
            return None;
        }
        let start = self.i + 1;
        self.i += 1;
        while self.i < self.b.len() {
            match self.b[self.i] {
                b'\\' => self.i += 2,
                b'"' => {
                    let s = std::str::from_utf8(&self.b[start..self.i])
                        .ok()?
                        .to_string();
                    self.i += 1;
                    return Some(s);
                }
                _ => self.i += 1,
            }
        }
        None
    }

    fn skip_value(&mut self) -> Option<()> {
        self.ws();
        match *self.b.get(self.i)? {
            b'"' => self.string().map(|_| ()),
            b'{' | b'[' => {
                let mut depth = 0usize;
                while self.i < self.b.len() {
                    match self.b[self.i] {
                        b'"' => {
                            self.string()?;
                            continue;
                        }
                        b'{' | b'[' => depth += 1,
                        b'}' | b']' => {
                            depth -= 1;
                            if depth == 0 {
                                self.i += 1;
                                return Some(());
                            }
                        }
                        _ => {}
                    }
                    self.i += 1;
                }
                None
            }
            _ => {
                while self.i < self.b.len() && !matches!(self.b[self.i], b',' | b'}' | b']') {
                    self.i += 1;
                }
                Some(())
            }
        }
    }

    /// Moves to the value of `seg` inside the container at the cursor.
    fn enter(&mut self, seg: &Seg) -> Option<()> {
        self.ws();
        match (seg, *self.b.get(self.i)?) {
            (Seg::Key(k), b'{') => {
                self.i += 1;
                loop {
                    self.ws();
                    let key = self.string()?;
                    self.ws();
                    if self.b.get(self.i) != Some(&b':') {
                        return None;
                    }
                    self.i += 1;
                    self.ws();
                    if &key == k {
                        return Some(());
                    }
                    self.skip_value()?;
                    self.ws();
                    match *self.b.get(self.i)? {
                        b',' => self.i += 1,
                        _ => return None,
                    }
                }
            }
            (Seg::Index(n), b'[') => {
                self.i += 1;
                for _ in 0..*n {
                    self.skip_value()?;
                    self.ws();
                    if self.b.get(self.i) != Some(&b',') {
                        return None;
                    }
                    self.i += 1;
                }
                self.ws();
                Some(())
            }
            _ => None,
        }
    }
}

/// (line, column), both from 1, of the value at `path`.
pub fn locate(text: &str, path: &str) -> Option<(usize, usize)> {
    let segs = parse_path(path)?;
    let mut sc = Scan {
        b: text.as_bytes(),
        i: 0,
    };
    for s in &segs {
        sc.enter(s)?;
    }
    sc.ws();
    let before = &text[..sc.i.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.len() - before.rfind('\n').map_or(0, |p| p + 1) + 1;
    Some((line, col))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_nested_values() {
        let t = "{\n  \"a\": 1,\n  \"shapes\": [\n    {\"m\": \"x\"},\n    {\"k\": [1, 2], \"material\": \"y\"}\n  ]\n}";
        assert_eq!(locate(t, "shapes[1].material"), Some((5, 31)));
        assert_eq!(locate(t, "a"), Some((2, 8)));
        assert_eq!(locate(t, "shapes[0]"), Some((4, 5)));
        assert_eq!(locate(t, "nope"), None);
        assert_eq!(locate(t, "shapes[5]"), None);
    }
}
