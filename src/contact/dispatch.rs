//! The one dispatch from a scene's [`ContactModel`] to a monomorphised [`Law`].
//!
//! The hot loops are generic over the law's parts, so the compiler emits one specialised loop
//! per combination a scene uses (and none of an unused part's code). Callers implement
//! [`LawVisitor`] (or [`NormalVisitor`] when only the normal part matters) and hand it to
//! [`ContactModel::dispatch`]; this file is the only place where the configuration enums meet
//! the law types.

use super::{
    AdhesionKind, AdhesionLaw, ConstantTorque, ContactModel, ElasticPlasticSpring, HertzNormal,
    Law, LinearNormal, NoAdhesion, NoFriction, NoRolling, NormalKind, NormalLaw, RollingKind,
    RollingLaw, ShearSpring, TangentialKind, TangentialLaw, WaltonBraun, WetCohesive,
};

/// Code generic over a whole contact law.
pub trait LawVisitor {
    /// what the visit returns
    type Output;
    /// Runs with the scene's law.
    fn visit<N: NormalLaw, T: TangentialLaw, R: RollingLaw, A: AdhesionLaw>(
        self,
        law: Law<N, T, R, A>,
    ) -> Self::Output;
}

/// Code generic over the normal part only (fewer instantiations).
pub trait NormalVisitor {
    /// what the visit returns
    type Output;
    /// Runs with the scene's normal law.
    fn visit<N: NormalLaw>(self, normal: N) -> Self::Output;
}

impl ContactModel {
    /// Calls `v` with the law this model selects.
    pub fn dispatch<V: LawVisitor>(&self, v: V) -> V::Output {
        match self.normal {
            NormalKind::Linear { .. } => self.with_tangential(LinearNormal, v),
            NormalKind::Hertz => self.with_tangential(HertzNormal, v),
            NormalKind::WaltonBraun { .. } => self.with_tangential(WaltonBraun, v),
        }
    }

    /// Calls `v` with the normal law this model selects.
    pub fn dispatch_normal<V: NormalVisitor>(&self, v: V) -> V::Output {
        match self.normal {
            NormalKind::Linear { .. } => v.visit(LinearNormal),
            NormalKind::Hertz => v.visit(HertzNormal),
            NormalKind::WaltonBraun { .. } => v.visit(WaltonBraun),
        }
    }

    fn with_tangential<N: NormalLaw, V: LawVisitor>(&self, n: N, v: V) -> V::Output {
        match self.tangential {
            TangentialKind::None => self.with_rolling(n, NoFriction, v),
            TangentialKind::Spring => self.with_rolling(n, ShearSpring, v),
        }
    }

    fn with_rolling<N: NormalLaw, T: TangentialLaw, V: LawVisitor>(
        &self,
        n: N,
        t: T,
        v: V,
    ) -> V::Output {
        match self.rolling {
            RollingKind::None => self.with_adhesion(n, t, NoRolling, v),
            RollingKind::ConstantTorque => self.with_adhesion(n, t, ConstantTorque, v),
            RollingKind::ElasticPlasticSpring => self.with_adhesion(n, t, ElasticPlasticSpring, v),
        }
    }

    fn with_adhesion<N: NormalLaw, T: TangentialLaw, R: RollingLaw, V: LawVisitor>(
        &self,
        n: N,
        t: T,
        r: R,
        v: V,
    ) -> V::Output {
        match self.adhesion {
            AdhesionKind::None => v.visit(Law::new(n, t, r, NoAdhesion)),
            AdhesionKind::WetCohesive => v.visit(Law::new(n, t, r, WetCohesive)),
        }
    }

    /// The history columns this model's law keeps.
    pub fn history_layout(&self) -> super::HistoryLayout {
        struct L;
        impl LawVisitor for L {
            type Output = super::HistoryLayout;
            fn visit<N: NormalLaw, T: TangentialLaw, R: RollingLaw, A: AdhesionLaw>(
                self,
                law: Law<N, T, R, A>,
            ) -> super::HistoryLayout {
                super::HistoryLayout::of(&law)
            }
        }
        self.dispatch(L)
    }
}
