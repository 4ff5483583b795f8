//! Buffer views and accessors: an accessor index in, its checked elements out (floats with
//! their accepted component types, or vertex indices), dense or sparse.

use gltf::json;
use json::accessor::{ComponentType, Type};
use json::validation::Checked;

use super::{Importer, MESH_QUANTIZATION};
use crate::error::Result;

/// A checked window on bytes of one element type: element `e` starts at `e * stride` in
/// `data`, and each of the window's elements lies inside `data`.
#[derive(Debug, Clone, Copy)]
struct Window<'a> {
    data: &'a [u8],
    stride: usize,
}

impl Window<'_> {
    /// Bytes `[at, at + N)` of element `e`'s component `c`.
    fn bytes<const N: usize>(&self, e: usize, c: usize) -> Option<[u8; N]> {
        let at = e.checked_mul(self.stride)?.checked_add(c.checked_mul(N)?)?;
        self.data.get(at..at.checked_add(N)?)?.try_into().ok()
    }

    /// Element `e` (component 0) as an unsigned integer of type `component`.
    fn uint(&self, component: ComponentType, e: usize) -> Option<u32> {
        Some(match component {
            ComponentType::U8 => u32::from(self.bytes::<1>(e, 0)?[0]),
            ComponentType::U16 => u32::from(u16::from_le_bytes(self.bytes::<2>(e, 0)?)),
            ComponentType::U32 => u32::from_le_bytes(self.bytes::<4>(e, 0)?),
            _ => return None,
        })
    }
}

/// How far apart a [`Window`]'s elements are.
#[derive(Debug, Clone, Copy)]
enum Stride {
    /// The bufferView's `byteStride` (at least the element size), tightly packed without one.
    View,
    /// Tightly packed; the bufferView must not have a `byteStride` (sparse indices and values).
    Packed,
}

/// A sparse accessor's checked substitutions: `count` strictly increasing element indices,
/// each below the accessor's count, and as many tightly packed replacement elements.
struct SparseData<'a> {
    count: usize,
    indices: Window<'a>,
    index_component: ComponentType,
    values: Window<'a>,
}

impl SparseData<'_> {
    /// Which replacement, if any, element `e` takes (a binary search of the indices).
    fn find(&self, e: usize) -> Option<usize> {
        let (mut lo, mut hi) = (0, self.count);
        while lo < hi {
            let mid = lo + (hi - lo) / 2;
            let i = self.indices.uint(self.index_component, mid)? as usize;
            match i.cmp(&e) {
                std::cmp::Ordering::Less => lo = mid + 1,
                std::cmp::Ordering::Greater => hi = mid,
                std::cmp::Ordering::Equal => return Some(mid),
            }
        }
        None
    }
}

/// A checked view of one accessor's `count` elements: its base (a window on its bufferView,
/// or zeros when it has none) with a sparse accessor's substitutions applied on reading.
/// Nothing is copied or allocated: every element is read in place.
pub(super) struct AccessorData<'a> {
    index: usize,
    /// The dense elements; `None` (a sparse accessor without a bufferView) reads as zeros.
    base: Option<Window<'a>>,
    sparse: Option<SparseData<'a>>,
    pub(super) count: usize,
    component: ComponentType,
    pub(super) ty: Type,
    normalized: bool,
}

impl AccessorData<'_> {
    /// Bytes `[at, at + N)` of element `e`'s component `c` (never out of range once built).
    fn bytes<const N: usize>(&self, e: usize, c: usize) -> Option<[u8; N]> {
        if e >= self.count {
            return None;
        }
        if let Some(sparse) = &self.sparse
            && let Some(k) = sparse.find(e)
        {
            return sparse.values.bytes(k, c);
        }
        match &self.base {
            Some(base) => base.bytes(e, c),
            None => {
                let end = c.checked_add(1)?.checked_mul(N)?;
                (end <= self.component.size() * self.ty.multiplicity()).then_some([0; N])
            }
        }
    }

    /// Component `c` of element `e` as a float: normalised integer types mapped to 0..1
    /// (unsigned) or −1..1 (signed, the most negative value clamped to −1), other integer types
    /// as their value (KHR_mesh_quantization); `UNSIGNED_INT` is not a float.
    fn float(&self, e: usize, c: usize) -> Option<f32> {
        let byte = || self.bytes::<1>(e, c).map(|[b]| b);
        let short = || self.bytes::<2>(e, c);
        Some(match (self.component, self.normalized) {
            (ComponentType::F32, _) => f32::from_le_bytes(self.bytes::<4>(e, c)?),
            (ComponentType::U8, true) => f32::from(byte()?) / 255.0,
            (ComponentType::U8, false) => f32::from(byte()?),
            (ComponentType::I8, true) => (f32::from(byte()?.cast_signed()) / 127.0).max(-1.0),
            (ComponentType::I8, false) => f32::from(byte()?.cast_signed()),
            (ComponentType::U16, true) => f32::from(u16::from_le_bytes(short()?)) / 65535.0,
            (ComponentType::U16, false) => f32::from(u16::from_le_bytes(short()?)),
            (ComponentType::I16, true) => (f32::from(i16::from_le_bytes(short()?)) / 32767.0).max(-1.0),
            (ComponentType::I16, false) => f32::from(i16::from_le_bytes(short()?)),
            (ComponentType::U32, _) => return None,
        })
    }

    /// Component 0 of element `e` as an unsigned integer (indices).
    fn uint(&self, e: usize) -> Option<u32> {
        Some(match self.component {
            ComponentType::U8 => u32::from(self.bytes::<1>(e, 0)?[0]),
            ComponentType::U16 => u32::from(u16::from_le_bytes(self.bytes::<2>(e, 0)?)),
            ComponentType::U32 => u32::from_le_bytes(self.bytes::<4>(e, 0)?),
            _ => return None,
        })
    }
}

fn type_name(ty: Type) -> &'static str {
    match ty {
        Type::Scalar => "SCALAR",
        Type::Vec2 => "VEC2",
        Type::Vec3 => "VEC3",
        Type::Vec4 => "VEC4",
        Type::Mat2 => "MAT2",
        Type::Mat3 => "MAT3",
        Type::Mat4 => "MAT4",
    }
}

fn component_name(component: ComponentType, normalized: bool) -> &'static str {
    match (component, normalized) {
        (ComponentType::F32, _) => "FLOAT",
        (ComponentType::U8, false) => "UNSIGNED_BYTE",
        (ComponentType::U8, true) => "normalized UNSIGNED_BYTE",
        (ComponentType::U16, false) => "UNSIGNED_SHORT",
        (ComponentType::U16, true) => "normalized UNSIGNED_SHORT",
        (ComponentType::U32, _) => "UNSIGNED_INT",
        (ComponentType::I8, false) => "BYTE",
        (ComponentType::I8, true) => "normalized BYTE",
        (ComponentType::I16, false) => "SHORT",
        (ComponentType::I16, true) => "normalized SHORT",
    }
}

/// The (component type, normalized) pairs a float attribute accepts; for a float, normalized
/// does not matter.
type Components = &'static [(ComponentType, bool)];

/// `NORMAL`, `TANGENT` and `POSITION` in core glTF.
const FLOAT_ONLY: Components = &[(ComponentType::F32, false)];

/// `TEXCOORD_n` in core glTF, and `COLOR_0`.
pub(super) const FLOAT_OR_UNORM: Components =
    &[(ComponentType::F32, false), (ComponentType::U8, true), (ComponentType::U16, true)];

/// `NORMAL` and `TANGENT` with KHR_mesh_quantization.
const FLOAT_OR_SNORM: Components =
    &[(ComponentType::F32, false), (ComponentType::I8, true), (ComponentType::I16, true)];

/// `POSITION` and `TEXCOORD_n` with KHR_mesh_quantization: float, or any 8- or 16-bit
/// integer, normalized or not.
const FLOAT_OR_ANY_SMALL_INT: Components = &[
    (ComponentType::F32, false),
    (ComponentType::I8, false),
    (ComponentType::I8, true),
    (ComponentType::U8, false),
    (ComponentType::U8, true),
    (ComponentType::I16, false),
    (ComponentType::I16, true),
    (ComponentType::U16, false),
    (ComponentType::U16, true),
];

impl<'a> Importer<'a> {
    /// Whether the model uses KHR_mesh_quantization (in `extensionsUsed` or
    /// `extensionsRequired`), which widens the component types of vertex attributes.
    fn quantized(&self) -> bool {
        let root = self.root;
        root.extensions_used.iter().chain(&root.extensions_required).any(|e| e == MESH_QUANTIZATION)
    }

    /// The component types `POSITION` may have.
    pub(super) fn position_components(&self) -> Components {
        if self.quantized() { FLOAT_OR_ANY_SMALL_INT } else { FLOAT_ONLY }
    }

    /// The component types `NORMAL` and `TANGENT` may have.
    pub(super) fn direction_components(&self) -> Components {
        if self.quantized() { FLOAT_OR_SNORM } else { FLOAT_ONLY }
    }

    /// The component types `TEXCOORD_n` may have.
    pub(super) fn texcoord_components(&self) -> Components {
        if self.quantized() { FLOAT_OR_ANY_SMALL_INT } else { FLOAT_OR_UNORM }
    }

    pub(super) fn accessor_json(&self, index: usize, role: &str) -> Result<&'a json::Accessor> {
        self.root
            .accessors
            .get(index)
            .ok_or_else(|| self.malformed(format!("{role} accessor {index} does not exist")))
    }

    /// Buffer view `view_index` and its bytes, after checking its range against its buffer;
    /// `what` (e.g. "POSITION accessor 3") names who asks, in errors.
    pub(super) fn view(&self, view_index: usize, what: &str) -> Result<(&'a json::buffer::View, &[u8])> {
        let view = self
            .root
            .buffer_views
            .get(view_index)
            .ok_or_else(|| self.malformed(format!("{what}: bufferView {view_index} does not exist")))?;
        let buffer_index = view.buffer.value();
        let buffer = self.buffers.get(buffer_index).ok_or_else(|| {
            self.malformed(format!("bufferView {view_index}: buffer {buffer_index} does not exist"))
        })?;
        let view_offset = view.byte_offset.map_or(0, |o| o.0);
        let view_length = view.byte_length.0;
        let data = view_offset
            .checked_add(view_length)
            .and_then(|end| {
                let (start, end) = (usize::try_from(view_offset).ok()?, usize::try_from(end).ok()?);
                buffer.get(start..end)
            })
            .ok_or_else(|| {
                self.malformed(format!(
                    "{what}: bufferView {view_index} (bytes {view_offset}..{}) runs past the end \
                     of buffer {buffer_index} ({} bytes)",
                    view_offset.saturating_add(view_length),
                    buffer.len()
                ))
            })?;
        Ok((view, data))
    }

    /// A checked window on `count` elements of `element` bytes from byte `offset` of bufferView
    /// `view_index`, with `count` as a `usize`; `what` (e.g. "POSITION accessor 3 sparse
    /// values") names who asks, in errors. `stride` says how far apart the elements are.
    fn window(
        &self,
        what: &str,
        view_index: usize,
        offset: u64,
        count: u64,
        element: usize,
        stride: Stride,
    ) -> Result<(Window<'_>, usize)> {
        let (view, view_data) = self.view(view_index, what)?;
        let stride = match (stride, view.byte_stride) {
            (Stride::View, Some(json::buffer::Stride(stride))) => {
                if stride < element {
                    return Err(self.malformed(format!(
                        "{what}: bufferView {view_index}'s byteStride {stride} is less than the \
                         {element}-byte element"
                    )));
                }
                stride
            }
            (Stride::Packed, Some(json::buffer::Stride(stride))) => {
                return Err(self.malformed(format!(
                    "{what}: bufferView {view_index} has byteStride {stride}, but sparse indices \
                     and values must be tightly packed (no byteStride)"
                )));
            }
            (_, None) => element,
        };
        let needed = match count {
            0 => Some(offset),
            n => (n - 1)
                .checked_mul(stride as u64)
                .and_then(|x| x.checked_add(element as u64))
                .and_then(|x| x.checked_add(offset)),
        };
        let fits = needed.is_some_and(|needed| needed <= view_data.len() as u64);
        let (Some(data), true, Ok(count)) =
            (usize::try_from(offset).ok().and_then(|o| view_data.get(o..)), fits, usize::try_from(count))
        else {
            return Err(self.malformed(format!(
                "{what} ({count} elements of {element} bytes, stride {stride}, at offset \
                 {offset}) runs past the end of bufferView {view_index} ({} bytes)",
                view_data.len()
            )));
        };
        Ok((Window { data, stride }, count))
    }

    /// Checks accessor `index`'s ranges (and a sparse accessor's substitutions) and gives a
    /// view of its elements.
    pub(super) fn accessor(&self, index: usize, role: &str) -> Result<AccessorData<'_>> {
        let acc = self.accessor_json(index, role)?;
        let what = format!("{role} accessor {index}");
        let (Checked::Valid(component), Checked::Valid(ty)) = (&acc.component_type, &acc.type_) else {
            return Err(self.malformed(format!("{what} has an invalid componentType or type")));
        };
        let component = component.0;
        let ty = *ty;
        let element = component.size() * ty.multiplicity();
        let offset = acc.byte_offset.map_or(0, |o| o.0);
        let (base, count) = match (acc.buffer_view, &acc.sparse) {
            (Some(view), _) => {
                let (window, count) =
                    self.window(&what, view.value(), offset, acc.count.0, element, Stride::View)?;
                (Some(window), count)
            }
            // A sparse accessor without a bufferView: its base is all zeros.
            (None, Some(_)) => {
                if offset != 0 {
                    return Err(self.malformed(format!("{what} has byteOffset {offset} but no bufferView")));
                }
                let count = usize::try_from(acc.count.0).map_err(|_| {
                    self.malformed(format!("{what} has {} elements, too many to address", acc.count.0))
                })?;
                (None, count)
            }
            (None, None) => return Err(self.malformed(format!("{what} has no bufferView"))),
        };
        let sparse = match &acc.sparse {
            Some(sparse) => Some(self.sparse(&what, sparse, count, element)?),
            None => None,
        };
        Ok(AccessorData { index, base, sparse, count, component, ty, normalized: acc.normalized })
    }

    /// Checks the substitutions of sparse accessor `what`, which has `count` elements of
    /// `element` bytes: every range, and that the indices strictly increase below `count`.
    /// Nothing is allocated: `sparse.count` is bounded by the indices' bytes before any loop.
    fn sparse(
        &self,
        what: &str,
        sparse: &json::accessor::sparse::Sparse,
        count: usize,
        element: usize,
    ) -> Result<SparseData<'_>> {
        let n = sparse.count.0;
        if n == 0 || n > count as u64 {
            return Err(self
                .malformed(format!("{what}: its sparse count {n} is not between 1 and its count {count}")));
        }
        let index_component = match sparse.indices.component_type {
            Checked::Valid(json::accessor::IndexComponentType(
                c @ (ComponentType::U8 | ComponentType::U16 | ComponentType::U32),
            )) => c,
            _ => {
                return Err(self.malformed(format!(
                    "{what}: its sparse indices have an invalid componentType; expected \
                     UNSIGNED_BYTE, UNSIGNED_SHORT or UNSIGNED_INT"
                )));
            }
        };
        let (indices, n) = self.window(
            &format!("{what} sparse indices"),
            sparse.indices.buffer_view.value(),
            sparse.indices.byte_offset.0,
            n,
            index_component.size(),
            Stride::Packed,
        )?;
        let (values, _) = self.window(
            &format!("{what} sparse values"),
            sparse.values.buffer_view.value(),
            sparse.values.byte_offset.0,
            n as u64,
            element,
            Stride::Packed,
        )?;
        let mut previous = None;
        for k in 0..n {
            let i = indices
                .uint(index_component, k)
                .ok_or_else(|| self.malformed(format!("{what}: sparse index {k} cannot be read")))?;
            if !usize::try_from(i).is_ok_and(|i| i < count) {
                return Err(self.malformed(format!(
                    "{what}: sparse index {i} (sparse element {k}) is out of range for its {count} \
                     elements"
                )));
            }
            if let Some(p) = previous
                && i <= p
            {
                return Err(self.malformed(format!(
                    "{what}: sparse indices must strictly increase, but sparse element {k} is {i} \
                     after {p}"
                )));
            }
            previous = Some(i);
        }
        Ok(SparseData { count: n, indices, index_component, values })
    }

    /// Reads an `N`-component float attribute that must have `vertices` elements;
    /// `components` are the accepted (component type, normalized) pairs.
    pub(super) fn floats<const N: usize>(
        &self,
        acc: &AccessorData<'_>,
        role: &str,
        vertices: usize,
        components: &[(ComponentType, bool)],
    ) -> Result<Vec<[f32; N]>> {
        let what = format!("{role} accessor {}", acc.index);
        let is_float = acc.component == ComponentType::F32;
        let accepted =
            components.iter().any(|&(c, n)| c == acc.component && (is_float || n == acc.normalized));
        if acc.ty.multiplicity() != N || acc.ty == Type::Mat2 || !accepted {
            let allowed: Vec<&str> = components.iter().map(|&(c, n)| component_name(c, n)).collect();
            return Err(self.malformed(format!(
                "{what} is {} {}; expected VEC{N} of {}",
                component_name(acc.component, acc.normalized),
                type_name(acc.ty),
                allowed.join(" or ")
            )));
        }
        if acc.count != vertices {
            return Err(
                self.malformed(format!("{what} has {} elements but POSITION has {vertices}", acc.count))
            );
        }
        let mut out = Vec::with_capacity(acc.count);
        for e in 0..acc.count {
            let mut v = [0.0f32; N];
            for (c, slot) in v.iter_mut().enumerate() {
                *slot = acc
                    .float(e, c)
                    .ok_or_else(|| self.malformed(format!("{what}: element {e} cannot be read")))?;
                if !slot.is_finite() {
                    return Err(self.malformed(format!("{what}: element {e} is not finite")));
                }
            }
            out.push(v);
        }
        Ok(out)
    }

    /// Reads the index list of a primitive with `vertices` vertices, checking every index.
    pub(super) fn indices(&self, index: usize, vertices: usize) -> Result<Vec<u32>> {
        let acc = self.accessor(index, "indices")?;
        let what = format!("indices accessor {index}");
        let ok_type = matches!(acc.component, ComponentType::U8 | ComponentType::U16 | ComponentType::U32);
        if acc.ty != Type::Scalar || !ok_type || acc.normalized {
            return Err(self.malformed(format!(
                "{what} is {} {}; expected SCALAR UNSIGNED_BYTE, UNSIGNED_SHORT or UNSIGNED_INT",
                component_name(acc.component, acc.normalized),
                type_name(acc.ty)
            )));
        }
        let mut out = Vec::with_capacity(acc.count);
        for e in 0..acc.count {
            let i =
                acc.uint(e).ok_or_else(|| self.malformed(format!("{what}: element {e} cannot be read")))?;
            if i as usize >= vertices {
                return Err(self.malformed(format!(
                    "{what}: index {i} (element {e}) is out of range for {vertices} vertices"
                )));
            }
            out.push(i);
        }
        Ok(out)
    }
}
