//! `arrive` targets of a rally placed at `virtual (u, v)` in a region: the frame
//! point is `f(w)`, the region's conformal map of the virtual point, known only once
//! the map is solved. The resolver leaves such a target NaN; this fills it in.

use std::borrow::Cow;

use num_complex::Complex64 as C;

use super::FieldModel;
use crate::resolve::program::{ExpectKind, Field};

/// The field with every virtual `arrive` target carried into the frame (borrowed
/// unchanged when it has none).
pub fn mapped<'a>(field: &'a Field, model: &FieldModel) -> Cow<'a, Field> {
    let any = field
        .verifies
        .iter()
        .flat_map(|v| &v.expects)
        .any(|e| e.virtual_target.is_some());
    if !any {
        return Cow::Borrowed(field);
    }
    let mut out = field.clone();
    for e in out.verifies.iter_mut().flat_map(|v| &mut v.expects) {
        if let (Some((region, w)), ExpectKind::Arrive { target, .. }) =
            (e.virtual_target, &mut e.kind)
        {
            let z = model.regions[region].map.forward(C::new(w[0], w[1]));
            *target = [z.re, z.im];
        }
    }
    Cow::Owned(out)
}
