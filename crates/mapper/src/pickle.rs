//! A small pickle virtual machine for PyTorch checkpoints.
//!
//! Only data is reconstructed: nothing is ever "called". Classes the VM does
//! not know (OmegaConf containers, the training script's own types, …) become
//! opaque [`Value::Object`]s holding their constructor arguments and state, so
//! a Lightning checkpoint's hyper-parameters load without being understood.
//! Two callables are interpreted because tensors depend on them:
//! `torch._utils._rebuild_tensor_v2` (and its relatives) and
//! `collections.OrderedDict`. Storages arrive as persistent ids
//! `('storage', <dtype class>, key, location, numel)` whose bytes live in the
//! archive's `data/<key>` entry.

use std::cell::RefCell;
use std::collections::{HashMap, HashSet};
use std::rc::Rc;

/// Why a pickle stream could not be decoded.
#[derive(Debug, thiserror::Error)]
#[error("pickle error at byte {offset}: {message}")]
pub struct PickleError {
    /// Byte offset of the offending opcode.
    pub offset: usize,
    /// What went wrong.
    pub message: String,
}

/// Element type of a torch storage, from its legacy class name.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StorageDtype {
    /// `FloatStorage`
    F32,
    /// `HalfStorage`
    F16,
    /// `BFloat16Storage`
    BF16,
    /// `DoubleStorage`
    F64,
    /// `LongStorage`
    I64,
    /// `IntStorage`
    I32,
    /// `ShortStorage`
    I16,
    /// `CharStorage`
    I8,
    /// `ByteStorage`
    U8,
    /// `BoolStorage`
    Bool,
}

impl StorageDtype {
    fn from_class(name: &str) -> Option<Self> {
        Some(match name {
            "FloatStorage" => Self::F32,
            "HalfStorage" => Self::F16,
            "BFloat16Storage" => Self::BF16,
            "DoubleStorage" => Self::F64,
            "LongStorage" => Self::I64,
            "IntStorage" => Self::I32,
            "ShortStorage" => Self::I16,
            "CharStorage" => Self::I8,
            "ByteStorage" => Self::U8,
            "BoolStorage" => Self::Bool,
            _ => return None,
        })
    }

    /// Size of one element in bytes.
    pub fn size(self) -> usize {
        match self {
            Self::F64 | Self::I64 => 8,
            Self::F32 | Self::I32 => 4,
            Self::F16 | Self::BF16 | Self::I16 => 2,
            Self::I8 | Self::U8 | Self::Bool => 1,
        }
    }

    /// Whether the elements are floating point.
    pub fn is_float(self) -> bool {
        matches!(self, Self::F32 | Self::F16 | Self::BF16 | Self::F64)
    }
}

/// A storage referenced by a persistent id.
#[derive(Debug, Clone, PartialEq)]
pub struct StorageRef {
    /// Name of the archive entry under `data/`.
    pub key: String,
    /// Element type.
    pub dtype: StorageDtype,
    /// Number of elements in the storage.
    pub numel: u64,
}

/// A tensor as `_rebuild_tensor_v2` describes it: a strided view of a storage.
#[derive(Debug, Clone, PartialEq)]
pub struct TensorRef {
    /// The backing storage.
    pub storage: Rc<StorageRef>,
    /// Offset of element 0, in elements.
    pub offset: u64,
    /// Sizes, outermost first.
    pub shape: Vec<u64>,
    /// Strides, in elements.
    pub stride: Vec<u64>,
}

/// An instance of a class the VM does not interpret.
#[derive(Debug, Clone)]
pub struct Object {
    /// `(module, name)` of the class or callable.
    pub class: (String, String),
    /// Constructor / call arguments.
    pub args: Vec<Value>,
    /// What `BUILD` set, if anything.
    pub state: Option<Value>,
}

/// A decoded pickle value.
#[derive(Debug, Clone)]
pub enum Value {
    /// `None`
    None,
    /// `True` / `False`
    Bool(bool),
    /// An integer that fits in 64 bits.
    Int(i64),
    /// A larger integer, as little-endian two's complement bytes.
    BigInt(Vec<u8>),
    /// A float.
    Float(f64),
    /// A text string.
    Str(String),
    /// A byte string.
    Bytes(Vec<u8>),
    /// A tuple.
    Tuple(Rc<Vec<Value>>),
    /// A list (or set); shared so later `APPENDS` reach memoised copies.
    List(Rc<RefCell<Vec<Value>>>),
    /// A dict as ordered pairs; keys need not be hashable here.
    Dict(Rc<RefCell<Vec<(Value, Value)>>>),
    /// A class or function reference.
    Global(Rc<(String, String)>),
    /// An opaque instance.
    Object(Rc<RefCell<Object>>),
    /// A torch storage.
    Storage(Rc<StorageRef>),
    /// A torch tensor.
    Tensor(Rc<TensorRef>),
}

impl Value {
    /// The string, if this is one.
    pub fn as_str(&self) -> Option<&str> {
        match self {
            Value::Str(s) => Some(s),
            _ => None,
        }
    }

    fn as_int(&self) -> Option<i64> {
        match self {
            Value::Int(i) => Some(*i),
            Value::Bool(b) => Some(i64::from(*b)),
            _ => None,
        }
    }

    /// Looks up a string key in a dict.
    pub fn get(&self, key: &str) -> Option<Value> {
        match self {
            Value::Dict(d) => d
                .borrow()
                .iter()
                .find(|(k, _)| k.as_str() == Some(key))
                .map(|(_, v)| v.clone()),
            _ => None,
        }
    }
}

struct Vm<'a> {
    data: &'a [u8],
    pos: usize,
    op_at: usize,
    stack: Vec<Value>,
    marks: Vec<usize>,
    memo: HashMap<u64, Value>,
    /// Every list, dict and object built, to break cycles among those the
    /// result does not reach (see [`load`]).
    made: Vec<Value>,
}

impl<'a> Vm<'a> {
    fn err<T>(&self, message: impl Into<String>) -> Result<T, PickleError> {
        Err(PickleError {
            offset: self.op_at,
            message: message.into(),
        })
    }

    fn take(&mut self, n: usize) -> Result<&'a [u8], PickleError> {
        match self.pos.checked_add(n).filter(|&e| e <= self.data.len()) {
            Some(end) => {
                let s = &self.data[self.pos..end];
                self.pos = end;
                Ok(s)
            }
            None => self.err("unexpected end of data"),
        }
    }

    fn u8(&mut self) -> Result<u8, PickleError> {
        Ok(self.take(1)?[0])
    }

    fn u16(&mut self) -> Result<u16, PickleError> {
        let b = self.take(2)?;
        Ok(u16::from_le_bytes([b[0], b[1]]))
    }

    fn u32(&mut self) -> Result<u32, PickleError> {
        let b = self.take(4)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }

    fn u64(&mut self) -> Result<u64, PickleError> {
        let b = self.take(8)?;
        Ok(u64::from_le_bytes(b.try_into().expect("8 bytes")))
    }

    fn len_u64(&mut self) -> Result<usize, PickleError> {
        let n = self.u64()?;
        usize::try_from(n).or_else(|_| self.err("length too large"))
    }

    fn line(&mut self) -> Result<&'a str, PickleError> {
        let rest = &self.data[self.pos..];
        let Some(nl) = rest.iter().position(|&b| b == b'\n') else {
            return self.err("unterminated text argument");
        };
        self.pos += nl + 1;
        std::str::from_utf8(&rest[..nl]).or_else(|_| self.err("text argument is not UTF-8"))
    }

    fn string(&mut self, n: usize) -> Result<Value, PickleError> {
        let b = self.take(n)?;
        match std::str::from_utf8(b) {
            Ok(s) => Ok(Value::Str(s.to_string())),
            Err(_) => self.err("string is not UTF-8"),
        }
    }

    fn pop(&mut self) -> Result<Value, PickleError> {
        match self.stack.pop() {
            Some(v) => Ok(v),
            None => self.err("stack underflow"),
        }
    }

    fn top(&mut self) -> Result<&mut Value, PickleError> {
        if self.stack.is_empty() {
            return self.err("stack underflow");
        }
        Ok(self.stack.last_mut().expect("non-empty"))
    }

    fn pop_mark(&mut self) -> Result<Vec<Value>, PickleError> {
        let Some(m) = self.marks.pop() else {
            return self.err("no MARK on the stack");
        };
        if m > self.stack.len() {
            return self.err("MARK above the stack top");
        }
        Ok(self.stack.split_off(m))
    }

    fn memo_get(&self, k: u64) -> Result<Value, PickleError> {
        match self.memo.get(&k) {
            Some(v) => Ok(v.clone()),
            None => self.err(format!("memo key {k} not found")),
        }
    }

    fn made(&mut self, v: Value) -> Value {
        self.made.push(v.clone());
        v
    }

    fn list(&mut self, items: Vec<Value>) -> Value {
        self.made(Value::List(Rc::new(RefCell::new(items))))
    }

    fn dict(&mut self, pairs: Vec<(Value, Value)>) -> Value {
        self.made(Value::Dict(Rc::new(RefCell::new(pairs))))
    }

    fn object(&mut self, class: (String, String), args: Vec<Value>) -> Value {
        self.made(Value::Object(Rc::new(RefCell::new(Object {
            class,
            args,
            state: None,
        }))))
    }

    fn memo_put(&mut self, k: u64) -> Result<(), PickleError> {
        let v = self.top()?.clone();
        self.memo.insert(k, v);
        Ok(())
    }

    fn int_list(&self, v: &Value, what: &str) -> Result<Vec<u64>, PickleError> {
        let items: Vec<Value> = match v {
            Value::Tuple(t) => t.to_vec(),
            Value::List(l) => l.borrow().clone(),
            _ => return self.err(format!("tensor {what} is not a tuple")),
        };
        items
            .iter()
            .map(|x| match x.as_int() {
                Some(i) if i >= 0 => Ok(i as u64),
                _ => self.err(format!("tensor {what} holds a non-integer")),
            })
            .collect()
    }

    fn rebuild_tensor(&self, args: &[Value]) -> Result<Value, PickleError> {
        let (Some(Value::Storage(storage)), Some(offset), Some(size), Some(stride)) = (
            args.first(),
            args.get(1).and_then(Value::as_int),
            args.get(2),
            args.get(3),
        ) else {
            return self.err("malformed _rebuild_tensor arguments");
        };
        let shape = self.int_list(size, "size")?;
        let stride = self.int_list(stride, "stride")?;
        if shape.len() != stride.len() || offset < 0 {
            return self.err("tensor size and stride disagree");
        }
        Ok(Value::Tensor(Rc::new(TensorRef {
            storage: storage.clone(),
            offset: offset as u64,
            shape,
            stride,
        })))
    }

    /// Applies a callable; only data-building callables are interpreted.
    fn call(&mut self, callable: Value, args: Vec<Value>) -> Result<Value, PickleError> {
        let Value::Global(g) = &callable else {
            // Calling the result of another call: keep it opaque.
            return Ok(self.object(("?".into(), "?".into()), args));
        };
        match (g.0.as_str(), g.1.as_str()) {
            ("torch._utils", "_rebuild_tensor_v2" | "_rebuild_tensor" | "_rebuild_tensor_v3") => {
                self.rebuild_tensor(&args)
            }
            ("torch._utils", "_rebuild_parameter" | "_rebuild_parameter_with_state") => {
                match args.into_iter().next() {
                    Some(t @ Value::Tensor(_)) => Ok(t),
                    _ => self.err("malformed _rebuild_parameter arguments"),
                }
            }
            ("collections", "OrderedDict") | ("builtins", "dict") => {
                let mut pairs = Vec::new();
                if let Some(Value::List(items)) = args.first() {
                    for item in items.borrow().iter() {
                        if let Value::Tuple(kv) = item {
                            if kv.len() == 2 {
                                pairs.push((kv[0].clone(), kv[1].clone()));
                            }
                        }
                    }
                }
                Ok(self.dict(pairs))
            }
            _ => Ok(self.object((g.0.clone(), g.1.clone()), args)),
        }
    }

    fn persistent_load(&self, pid: Value) -> Result<Value, PickleError> {
        let Value::Tuple(t) = &pid else {
            return self.err("persistent id is not a tuple");
        };
        match (
            t.first().and_then(Value::as_str),
            t.get(1),
            t.get(2),
            t.get(4).and_then(Value::as_int),
        ) {
            (Some("storage"), Some(Value::Global(class)), Some(key), Some(numel)) if numel >= 0 => {
                let Some(dtype) = StorageDtype::from_class(&class.1) else {
                    return self.err(format!("unsupported storage type {}.{}", class.0, class.1));
                };
                let key = match key {
                    Value::Str(s) => s.clone(),
                    Value::Int(i) => i.to_string(),
                    _ => return self.err("storage key is not a string"),
                };
                Ok(Value::Storage(Rc::new(StorageRef {
                    key,
                    dtype,
                    numel: numel as u64,
                })))
            }
            _ => self.err("unsupported persistent id"),
        }
    }

    fn run(&mut self) -> Result<Value, PickleError> {
        loop {
            self.op_at = self.pos;
            let op = self.u8()?;
            match op {
                0x80 => {
                    self.u8()?;
                }
                0x95 => {
                    self.u64()?;
                }
                b'.' => return self.pop(),
                b'(' => self.marks.push(self.stack.len()),
                b'0' => {
                    self.pop()?;
                }
                b'1' => {
                    self.pop_mark()?;
                }
                b'2' => {
                    let v = self.top()?.clone();
                    self.stack.push(v);
                }
                b'N' => self.stack.push(Value::None),
                0x88 => self.stack.push(Value::Bool(true)),
                0x89 => self.stack.push(Value::Bool(false)),
                b'J' => {
                    let v = self.u32()? as i32;
                    self.stack.push(Value::Int(i64::from(v)));
                }
                b'K' => {
                    let v = self.u8()?;
                    self.stack.push(Value::Int(i64::from(v)));
                }
                b'M' => {
                    let v = self.u16()?;
                    self.stack.push(Value::Int(i64::from(v)));
                }
                0x8a | 0x8b => {
                    let n = if op == 0x8a {
                        usize::from(self.u8()?)
                    } else {
                        self.u32()? as usize
                    };
                    let b = self.take(n)?;
                    let v = if n == 0 {
                        Value::Int(0)
                    } else if n <= 8 {
                        // Sign-extend the little-endian two's complement bytes.
                        let fill = if b[n - 1] & 0x80 != 0 { 0xFF } else { 0 };
                        let mut buf = [fill; 8];
                        buf[..n].copy_from_slice(b);
                        Value::Int(i64::from_le_bytes(buf))
                    } else {
                        Value::BigInt(b.to_vec())
                    };
                    self.stack.push(v);
                }
                b'I' | b'L' => {
                    let line = self.line()?.trim_end_matches('L');
                    let v = match line {
                        "00" => Value::Bool(false),
                        "01" => Value::Bool(true),
                        s => match s.parse::<i64>() {
                            Ok(i) => Value::Int(i),
                            Err(_) => return self.err("bad INT literal"),
                        },
                    };
                    self.stack.push(v);
                }
                b'G' => {
                    let b = self.take(8)?;
                    self.stack.push(Value::Float(f64::from_be_bytes(
                        b.try_into().expect("8 bytes"),
                    )));
                }
                b'F' => {
                    let line = self.line()?;
                    match line.trim().parse::<f64>() {
                        Ok(f) => self.stack.push(Value::Float(f)),
                        Err(_) => return self.err("bad FLOAT literal"),
                    }
                }
                b'X' => {
                    let n = self.u32()? as usize;
                    let v = self.string(n)?;
                    self.stack.push(v);
                }
                0x8c => {
                    let n = usize::from(self.u8()?);
                    let v = self.string(n)?;
                    self.stack.push(v);
                }
                0x8d => {
                    let n = self.len_u64()?;
                    let v = self.string(n)?;
                    self.stack.push(v);
                }
                b'T' | b'U' | b'B' | b'C' | 0x8e | 0x96 => {
                    let n = match op {
                        b'U' | b'C' => usize::from(self.u8()?),
                        b'T' | b'B' => self.u32()? as usize,
                        _ => self.len_u64()?,
                    };
                    let b = self.take(n)?.to_vec();
                    self.stack.push(Value::Bytes(b));
                }
                b')' => self.stack.push(Value::Tuple(Rc::new(Vec::new()))),
                b't' => {
                    let items = self.pop_mark()?;
                    self.stack.push(Value::Tuple(Rc::new(items)));
                }
                0x85..=0x87 => {
                    let n = usize::from(op - 0x84);
                    if self.stack.len() < n {
                        return self.err("stack underflow");
                    }
                    let items = self.stack.split_off(self.stack.len() - n);
                    self.stack.push(Value::Tuple(Rc::new(items)));
                }
                b']' | 0x8f => {
                    let v = self.list(Vec::new());
                    self.stack.push(v);
                }
                b'l' | 0x91 => {
                    let items = self.pop_mark()?;
                    let v = self.list(items);
                    self.stack.push(v);
                }
                b'a' => {
                    let v = self.pop()?;
                    match self.top()? {
                        Value::List(l) => l.borrow_mut().push(v),
                        _ => return self.err("APPEND to a non-list"),
                    }
                }
                b'e' | 0x90 => {
                    let items = self.pop_mark()?;
                    match self.top()? {
                        Value::List(l) => l.borrow_mut().extend(items),
                        // `list` subclasses rebuilt opaquely: keep the items.
                        Value::Object(o) => o.borrow_mut().args.extend(items),
                        _ => return self.err("APPENDS to a non-list"),
                    }
                }
                b'}' => {
                    let v = self.dict(Vec::new());
                    self.stack.push(v);
                }
                b'd' => {
                    let items = self.pop_mark()?;
                    if items.len() % 2 != 0 {
                        return self.err("odd number of DICT items");
                    }
                    let mut it = items.into_iter();
                    let mut pairs = Vec::new();
                    while let (Some(k), Some(v)) = (it.next(), it.next()) {
                        pairs.push((k, v));
                    }
                    let v = self.dict(pairs);
                    self.stack.push(v);
                }
                b's' => {
                    let v = self.pop()?;
                    let k = self.pop()?;
                    match self.top()? {
                        Value::Dict(d) => d.borrow_mut().push((k, v)),
                        Value::Object(_) => {}
                        _ => return self.err("SETITEM on a non-dict"),
                    }
                }
                b'u' => {
                    let items = self.pop_mark()?;
                    if items.len() % 2 != 0 {
                        return self.err("odd number of SETITEMS items");
                    }
                    match self.top()? {
                        Value::Dict(d) => {
                            let mut d = d.borrow_mut();
                            let mut it = items.into_iter();
                            while let (Some(k), Some(v)) = (it.next(), it.next()) {
                                d.push((k, v));
                            }
                        }
                        // A dict subclass we keep opaque (e.g. a config node).
                        Value::Object(_) => {}
                        _ => return self.err("SETITEMS on a non-dict"),
                    }
                }
                b'c' => {
                    let module = self.line()?.to_string();
                    let name = self.line()?.to_string();
                    self.stack.push(Value::Global(Rc::new((module, name))));
                }
                0x93 => {
                    let name = self.pop()?;
                    let module = self.pop()?;
                    match (module, name) {
                        (Value::Str(m), Value::Str(n)) => {
                            self.stack.push(Value::Global(Rc::new((m, n))))
                        }
                        _ => return self.err("STACK_GLOBAL needs two strings"),
                    }
                }
                b'R' => {
                    let args = self.pop()?;
                    let callable = self.pop()?;
                    let args = match args {
                        Value::Tuple(t) => t.to_vec(),
                        _ => return self.err("REDUCE arguments are not a tuple"),
                    };
                    let v = self.call(callable, args)?;
                    self.stack.push(v);
                }
                0x81 => {
                    let args = self.pop()?;
                    let cls = self.pop()?;
                    let args = match args {
                        Value::Tuple(t) => t.to_vec(),
                        _ => return self.err("NEWOBJ arguments are not a tuple"),
                    };
                    let v = self.call(cls, args)?;
                    self.stack.push(v);
                }
                0x92 => {
                    let _kwargs = self.pop()?;
                    let args = self.pop()?;
                    let cls = self.pop()?;
                    let args = match args {
                        Value::Tuple(t) => t.to_vec(),
                        _ => return self.err("NEWOBJ_EX arguments are not a tuple"),
                    };
                    let v = self.call(cls, args)?;
                    self.stack.push(v);
                }
                b'b' => {
                    let state = self.pop()?;
                    // Attributes on dicts and tensors (`_metadata`, parameter
                    // state) are irrelevant to the weights.
                    if let Value::Object(o) = self.top()? {
                        o.borrow_mut().state = Some(state);
                    }
                }
                b'q' => {
                    let k = u64::from(self.u8()?);
                    self.memo_put(k)?;
                }
                b'r' => {
                    let k = u64::from(self.u32()?);
                    self.memo_put(k)?;
                }
                b'p' => {
                    let k = self
                        .line()?
                        .parse::<u64>()
                        .or_else(|_| self.err("bad PUT index"))?;
                    self.memo_put(k)?;
                }
                0x94 => {
                    let k = self.memo.len() as u64;
                    self.memo_put(k)?;
                }
                b'h' => {
                    let k = u64::from(self.u8()?);
                    let v = self.memo_get(k)?;
                    self.stack.push(v);
                }
                b'j' => {
                    let k = u64::from(self.u32()?);
                    let v = self.memo_get(k)?;
                    self.stack.push(v);
                }
                b'g' => {
                    let k = self
                        .line()?
                        .parse::<u64>()
                        .or_else(|_| self.err("bad GET index"))?;
                    let v = self.memo_get(k)?;
                    self.stack.push(v);
                }
                b'Q' => {
                    let pid = self.pop()?;
                    let v = self.persistent_load(pid)?;
                    self.stack.push(v);
                }
                other => return self.err(format!("unsupported opcode 0x{other:02x}")),
            }
        }
    }
}

/// Decodes one pickle stream.
///
/// A pickle can make containers that hold themselves (`SETITEM` of a dict
/// into itself; OmegaConf nodes keep their `_parent`), which `Rc` never
/// frees. The VM empties every container it built that the result does not
/// reach (all of them on an error); a caller done with the result calls
/// [`unlink`].
pub fn load(data: &[u8]) -> Result<Value, PickleError> {
    let mut vm = Vm {
        data,
        pos: 0,
        op_at: 0,
        stack: Vec::new(),
        marks: Vec::new(),
        memo: HashMap::new(),
        made: Vec::new(),
    };
    let result = vm.run();
    let keep = match &result {
        Ok(root) => reachable(root).0,
        Err(_) => HashSet::new(),
    };
    for v in &vm.made {
        if address(v).is_some_and(|a| !keep.contains(&a)) {
            clear(v);
        }
    }
    result
}

/// Empties every list, dict and object reachable from `value`, so that
/// reference cycles among them are freed.
pub fn unlink(value: &Value) {
    reachable(value).1.iter().for_each(clear);
}

fn address(v: &Value) -> Option<*const ()> {
    match v {
        Value::List(l) => Some(Rc::as_ptr(l).cast()),
        Value::Dict(d) => Some(Rc::as_ptr(d).cast()),
        Value::Object(o) => Some(Rc::as_ptr(o).cast()),
        Value::Tuple(t) => Some(Rc::as_ptr(t).cast()),
        _ => None,
    }
}

/// The containers and tuples reachable from `root`, each once. Iterative,
/// so deep nesting cannot overflow the stack, and shared tuples are not
/// walked again.
fn reachable(root: &Value) -> (HashSet<*const ()>, Vec<Value>) {
    let mut seen = HashSet::new();
    let mut found = Vec::new();
    let mut todo = vec![root.clone()];
    while let Some(v) = todo.pop() {
        match address(&v) {
            Some(a) if seen.insert(a) => {}
            _ => continue,
        }
        match &v {
            Value::List(l) => todo.extend(l.borrow().iter().cloned()),
            Value::Dict(d) => {
                for (k, x) in d.borrow().iter() {
                    todo.push(k.clone());
                    todo.push(x.clone());
                }
            }
            Value::Object(o) => {
                let o = o.borrow();
                todo.extend(o.args.iter().cloned());
                todo.extend(o.state.clone());
            }
            Value::Tuple(t) => todo.extend(t.iter().cloned()),
            _ => {}
        }
        found.push(v);
    }
    (seen, found)
}

/// Empties one container; its children stay alive where anything else
/// holds them.
fn clear(v: &Value) {
    match v {
        Value::List(l) => l.borrow_mut().clear(),
        Value::Dict(d) => d.borrow_mut().clear(),
        Value::Object(o) => {
            let mut o = o.borrow_mut();
            o.args.clear();
            o.state = None;
        }
        _ => {}
    }
}

/// The named tensors of a checkpoint: `root["state_dict"]` if present,
/// otherwise `root` itself when it is a dict (a bare `torch.save(state_dict)`).
pub fn state_dict_tensors(root: &Value) -> Option<Vec<(String, Rc<TensorRef>)>> {
    let dict = root.get("state_dict").unwrap_or_else(|| root.clone());
    let Value::Dict(d) = dict else {
        return None;
    };
    let out = d
        .borrow()
        .iter()
        .filter_map(|(k, v)| match (k, v) {
            (Value::Str(k), Value::Tensor(t)) => Some((k.clone(), t.clone())),
            _ => None,
        })
        .collect();
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Protocol-2 bytes for `{"a": [1, -2, 3.5], "b": (True, None)}` with
    /// memo reuse, as CPython's `pickle.dumps(..., protocol=2)` lays them out
    /// (hand-assembled from the opcode table).
    #[test]
    fn decodes_basic_containers() {
        let mut p = vec![
            0x80, 2, b'}', b'q', 0, b'(', b'X', 1, 0, 0, 0, b'a', b'q', 1, b']', b'q', 2, b'(',
        ];
        p.extend_from_slice(&[b'K', 1, b'J']);
        p.extend_from_slice(&(-2i32).to_le_bytes());
        p.push(b'G');
        p.extend_from_slice(&3.5f64.to_be_bytes());
        p.extend_from_slice(&[
            b'e', b'X', 1, 0, 0, 0, b'b', 0x88, b'N', 0x86, b'u', b'h', 2, b'0', b'.',
        ]);
        // The trailing BINGET/POP exercises the memo without changing the result.
        let v = load(&p).unwrap();
        let a = v.get("a").unwrap();
        let Value::List(l) = a else {
            panic!("a is {a:?}")
        };
        let l = l.borrow();
        assert!(matches!(l[0], Value::Int(1)));
        assert!(matches!(l[1], Value::Int(-2)));
        assert!(matches!(l[2], Value::Float(f) if f == 3.5));
        assert!(matches!(v.get("b"), Some(Value::Tuple(t)) if t.len() == 2));
    }

    #[test]
    fn rejects_truncated_and_unknown() {
        assert!(load(&[0x80, 2, b'}']).is_err());
        assert!(load(&[0x80, 2, 0xff]).is_err());
        assert!(load(b".").is_err());
        assert!(load(b"a.").is_err());
    }

    #[test]
    fn long1_sign_extends() {
        let v = load(&[0x8a, 2, 0xff, 0xfe, b'.']).unwrap();
        assert!(matches!(v, Value::Int(-257)));
    }
}
