"""Model specs exercised by the property tests: every registered model and preset at its
defaults (from the registries, so a new model module is tested the moment it exists),
plus typical and extreme parameters.

Extremes stay within what the default albedo quadrature resolves (lobes no sharper
than about exponent 200 / roughness 0.1); sharper limits are covered by the analytic
normalisation tests in test_known_values.py.
"""

from brdfactor.registry import MODELS, PRESETS

_EXTRA = [
    "lambert", "lambert:albedo=1", "lambert:albedo=0",
    "phong", "phong:kd=0,ks=1,n=0", "phong:kd=0,ks=1,n=200", "phong:kd=1,ks=0,n=5",
    "blinn-phong", "blinn-phong:kd=0,ks=1,n=1", "blinn-phong:kd=0.2,ks=0.8,n=200",
    "ggx", "ggx:alpha=0.1,f0=1,kd=0,ks=1", "ggx:alpha=1,f0=1", "ggx:alpha=0.4,f0=0.04,kd=0.8,ks=0.2",
    "ggx-aniso", "ggx-aniso:alpha_x=1,alpha_y=0.1,f0=1", "ggx-aniso:alpha_x=0.3,alpha_y=0.3",
    "beckmann", "beckmann:alpha=0.1,f0=1", "beckmann:alpha=1,f0=1,kd=0,ks=1",
    "ward", "ward:alpha_x=1,alpha_y=1,rho_d=0,rho_s=1", "ward:alpha_x=0.1,alpha_y=0.5,rho_d=0,rho_s=1",
    "ward:alpha_x=0.2,alpha_y=0.2,rho_d=0.5,rho_s=0.5",
    "ashikhmin-shirley", "ashikhmin-shirley:nu=0,nv=0,Rd=0,Rs=1",
    "ashikhmin-shirley:nu=10,nv=200,Rd=1,Rs=0.05", "ashikhmin-shirley:nu=50,nv=50,Rd=0.5,Rs=1",
    "ashikhmin-shirley:nu=1,nv=1,Rd=1,Rs=0",
    "oren-nayar", "oren-nayar:sigma=0,albedo=1", "oren-nayar:sigma=1.5,albedo=1",
    "lafortune", "lafortune:c1x=-0.5,c1y=-1.5,c1z=1,n1=10",
    "lafortune:c1x=0.8,c1y=0.8,c1z=1,n1=5,rho1=0.3,rho2=0.2,c2x=-1,c2y=-1,c2z=1,n2=30",
    "velvet", "velvet:alpha=0.25,sheen=1,kd=0", "velvet:alpha=1,sheen=0.5,kd=0.5",
    "poulin-fournier", "poulin-fournier:d=2,kd=0,ks=1,n=30", "poulin-fournier:d=0.3,kd=1,ks=0,n=1",
    "poulin-fournier:d=1,kd=0.2,ks=0.8,n=200", "poulin-fournier:d=1.4,kd=0,ks=1,n=0",
    "poulin-fournier:d=0.01,kd=0.5,ks=0.5,n=10", "satin",
]

SPECS = list(dict.fromkeys([*MODELS.choices, *PRESETS.choices, *_EXTRA]))

#: the models this release ships (a guard against losing a module; new ones need no entry)
MODEL_NAMES = ["lambert", "phong", "blinn-phong", "ggx", "ggx-aniso", "beckmann", "ward",
               "ashikhmin-shirley", "oren-nayar", "lafortune", "velvet", "poulin-fournier"]
PRESET_NAMES = ["satin"]
