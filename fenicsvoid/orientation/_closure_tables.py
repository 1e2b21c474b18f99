# SPDX-License-Identifier: MIT
"""Coefficient tables of the fitted closures, typed as printed (spec 06 §5, App. C.2 and Table C.1).

Every table keeps the layout of the spec: tables printed with one row per principal component
``k = 1, 2, 3`` (``Ā11, Ā22, Ā33``) are stored as ``(3, n_terms)``; tables printed transposed
(one row per polynomial term) carry the suffix ``_T`` and are stored as printed,
``(n_terms, 3)``. :data:`ORTHOTROPIC` assembles them into ``(3, n_terms)`` coefficient matrices
with the monomial exponents ``(p, q)`` of ``Λ1^p Λ2^q`` of every column, so that no table relies
on an implicit term order:

* binomial order (Eq. 6.95): ``P_k = Λ1^(i-j) Λ2^j``, ``k = j + i(i+1)/2``, ``j = 0..i``,
  ``i = 0..n`` (:func:`binomial_terms`);
* VST is printed in Verweyst's order (:data:`VST_TERMS`), not the binomial one (spec §9 A7); its
  exponents are stored with it. :data:`VST_BINOMIAL_ROWS` is the code's map ``pt`` (1-based)
  from binomial row to printed row, kept for the test that the two agree;
* rational closures (WTZ, LAR32) are ``Ā_k = N_k / Q_k`` column by column (Eq. 6.96), numerator
  order 3 and denominator order 2.

Table C.1 (IBOF) is stored as printed: rows ``k = 0..20`` in the binomial order of
``II^(i-j) III^j`` (Eq. 6.109), columns ``β3, β4, β6``.

Every value was checked against the dissertation's Appendix C.2 text (identical digits).
"""

import numpy as np

__all__ = ["EBF_LIN", "EBF_QDR", "FFLAR4_T", "IBOF_T", "LAR32_DEN_T", "LAR32_NUM_T", "LAR4_T",
           "NAT1", "NAT2", "ORF", "ORS", "ORTHOTROPIC", "ORW", "ORW3_T", "VST_BINOMIAL_ROWS",
           "VST_T", "VST_TERMS", "WTZ_DEN_T", "WTZ_NUM_T", "binomial_terms"]


def _table(*rows):
    """Return the rows as a read-only float array."""
    out = np.array(rows, dtype=float)
    out.setflags(write=False)
    return out


def binomial_terms(n):
    """Exponents ``(p, q)`` of ``Λ1^p Λ2^q`` in the binomial order of Eq. 6.95.

    Args:
        n: Polynomial order.

    Returns:
        Tuple of ``(n + 1)(n + 2)/2`` pairs ``(i - j, j)``, ``j = 0..i``, ``i = 0..n``.
    """
    return tuple((i - j, j) for i in range(n + 1) for j in range(i + 1))


# General linear orthotropic closure, App. C.2.1.1: (1/7)·[[-3/5, 6, 0], [-3/5, 0, 6],
# [27/5, -6, -6]]; rows k = 1, 2, 3; binomial n = 1.
EBF_LIN = _table(
    (-3 / 35, 6 / 7, 0.0),
    (-3 / 35, 0.0, 6 / 7),
    (27 / 35, -6 / 7, -6 / 7),
)

# ORS (Cintra & Tucker, orthotropic smooth), App. C.2.1.1; rows k = 1, 2, 3; binomial n = 1.
ORS = _table(
    (-0.15, 1.15, -0.10),
    (-0.15, 0.15, 0.90),
    (0.60, -0.60, -0.60),
)

# General quadratic orthotropic closure, App. C.2.1.2; rows k = 1, 2, 3; binomial n = 2.
EBF_QDR = _table(
    (0, 0, 0, 1, 0, 0),
    (0, 0, 0, 0, 0, 1),
    (1, -2, -2, 1, 2, 1),
)

# NAT1 (Kuzmin, exact midpoint fit), App. C.2.1.2; rows k = 1, 2, 3; binomial n = 2.
NAT1 = _table(
    (0.0708,  0.3236, -0.3776, 0.6056, 0.4124, 0.3068),
    (0.0708, -0.2792,  0.2252, 0.2084, 0.4124, 0.7040),
    (1.1880, -2.0136, -2.1264, 0.8256, 1.7640, 0.9384),
)

# ORF (Cintra & Tucker), App. C.2.1.2; rows k = 1, 2, 3; binomial n = 2.
ORF = _table(
    (0.060964,  0.371243, -0.369160, 0.555301, 0.371218, 0.318266),
    (0.124711, -0.389402,  0.086169, 0.258844, 0.544992, 0.796080),
    (1.228982, -2.054116, -2.260574, 0.821548, 1.819756, 1.053907),
)

# ORW (= ORW2, Chung & Kwon), App. C.2.1.2; rows k = 1, 2, 3; binomial n = 2.
ORW = _table(
    (0.070055,  0.339376, -0.396796, 0.590331, 0.411944, 0.333693),
    (0.115177, -0.368267,  0.094820, 0.252880, 0.535224, 0.800181),
    (1.249811, -2.148297, -2.290157, 0.898521, 1.934914, 1.044147),
)

# NAT2 (natural, extended quadratic fit), App. C.2.1.3; rows k = 1, 2, 3; binomial n = 3.
NAT2 = _table(
    (0,  0.5,    0, 0.5, -0.6,   0, 0, 0.6, 0.6, 0),
    (0,    0,  0.5,   0, -0.6, 0.5, 0, 0.6, 0.6, 0),
    (1, -1.5, -1.5, 0.5,  0.4, 0.5, 0, 0.6, 0.6, 0),
)

# ORW3 (Chung & Kwon), App. C.2.1.3, printed transposed: rows = binomial terms (n = 3), columns k.
ORW3_T = _table(
    (-0.1480648093, -0.2106349673,  0.4868019601),
    ( 0.8084618453,  0.9092350296,  0.5776328438),
    ( 0.7765597096,  1.1104441966,  0.4605743789),
    ( 0.3722003446, -1.2840654776, -2.2462007509),
    (-1.7366749542, -2.5375632310, -4.8900459209),
    (-1.3431772379,  0.1260059291, -1.9088154281),
    (-0.0324756095,  0.5856304774,  1.1817992322),
    ( 0.8895946393,  1.9988098293,  4.0544348937),
    ( 1.7367571741,  1.4863151577,  3.8542602127),
    ( 0.6631716575, -0.0756740034,  0.9512305286),
)

# WTZ numerator (Wetzel), App. C.2.1.3, transposed: rows = binomial terms (n = 3).
WTZ_NUM_T = _table(
    ( 0.1433751825,  0.1433751825,  0.9685744898),
    (-0.6566650339, -0.5209453949, -2.5526857671),
    (-0.5106016916, -0.6463213306, -2.5756669706),
    ( 3.5295952199,  0.6031924921,  2.2044050704),
    ( 4.4349137241,  2.3303190917,  4.4520903005),
    ( 0.1229618909,  5.1539592511,  2.2485545147),
    (-2.9144388828, -0.2256222796, -0.6202937932),
    (-5.5556896198, -1.6481269200, -1.8811803355),
    (-2.8284365891, -5.4494528976, -1.9023485762),
    ( 0.2292109036, -3.7461520908, -0.6414620339),
)

# WTZ denominator, transposed: rows = binomial terms (m = 2).
WTZ_DEN_T = _table(
    ( 1.0000000000,  1.0000000000,  1.0000000000),
    ( 0.7257989503,  0.6916858207, -1.2134964928),
    ( 3.0941511876,  3.1282643172, -1.2128608265),
    (-1.6239324646, -1.5898193351,  0.2393747647),
    (-4.7303686308, -4.7303686308,  0.6004510415),
    (-3.1742364608, -3.2083495904,  0.2162486576),
)

# LAR32 numerator (Mullens), App. C.2.1.3, transposed: rows = binomial terms (n = 3).
LAR32_NUM_T = _table(
    ( 0.087602233,  0.156805152,  1.072423739),
    ( 0.028205550, -0.577818864, -2.803554028),
    (-0.426784335, -0.514280920, -2.661576129),
    ( 1.274677110,  0.684250887,  2.389379765),
    ( 0.876469059,  2.132305029,  4.566728489),
    ( 0.602031647,  3.454835266,  2.097523143),
    (-1.066583115, -0.263237143, -0.658248930),
    (-1.918931146, -1.614122610, -1.904704744),
    (-0.934291306, -4.005261132, -1.754978355),
    (-0.262854903, -2.228133231, -0.508282668),
)

# LAR32 denominator, transposed: rows = binomial terms (m = 2).
LAR32_DEN_T = _table(
    ( 1.000000000,  1.000000000,  1.000000000),
    (-0.244001948,  0.365652907, -1.068512526),
    (-0.574150861,  1.385725477, -0.771356469),
    (-0.432097367, -1.359687152,  0.067386858),
    (-0.895226091, -2.866357848,  0.206908269),
    (-0.462709527, -1.518996192, -0.248999874),
)

# VST (Verweyst), App. C.2.1.3 quartic, transposed, rows in the printed (Verweyst) order VST_TERMS.
VST_T = _table(
    (  0.6363,   0.6363,   2.7405),
    ( -1.8727,  -3.3153,  -9.1220),
    ( -4.4797,  -3.0371, -12.2571),
    ( 11.9590,  11.8273,  34.3199),
    (  3.8446,   6.8815,  13.8295),
    ( 11.3421,   8.4368,  25.8685),
    (-10.9583, -15.9121, -37.7029),
    (-20.7278, -15.1516, -50.2756),
    ( -2.1162,  -6.4873, -10.8802),
    (-12.3876,  -8.6389, -26.9637),
    (  9.8160,   9.3252,  27.3347),
    (  3.4790,   7.7468,  15.2651),
    ( 11.7493,   7.4815,  26.1135),
    (  0.5080,   2.2848,   3.4321),
    (  4.8837,   3.5977,  10.6117),
)

# FFLAR4 (Mullens), transposed: rows = binomial terms (n = 4).
FFLAR4_T = _table(
    (  0.678225884,   0.748226727,   3.167356369),
    ( -3.834359034,  -4.249612053, -13.288266400),
    ( -2.664862865,  -2.987266447, -11.680179330),
    (  9.746185193,   8.641488072,  23.788431340),
    ( 14.209962670,  14.938209410,  43.700607680),
    (  2.700369681,   5.974489008,  17.383121430),
    ( -8.013024236,  -7.521216405, -19.959054610),
    (-22.447252700, -21.757217160, -58.354308000),
    (-13.078649640, -15.798676320, -49.513705640),
    ( -0.125467689,  -3.616551654, -11.755525930),
    (  2.417857515,   2.376441613,   6.291273472),
    ( 10.563248410,  10.222185780,  25.844317920),
    ( 12.689484570,  12.640352670,  35.425354130),
    (  2.487386515,   4.788201652,  18.226443930),
    ( -0.328195677,   1.056519961,   2.925785795),
)

# LAR4 (Mullens), transposed: rows = binomial terms (n = 4).
LAR4_T = _table(
    (  0.813175172,   1.768619587,   4.525066937),
    ( -3.065410883,  -9.826017151, -19.259137620),
    ( -4.659333003,  -6.484058476, -17.650178090),
    (  6.329870878,  19.986994700,  33.901239610),
    ( 14.747639770,  28.905936750,  61.543979540),
    (  9.739797775,  10.759963010,  28.467355970),
    ( -4.216519964, -17.715409270, -27.768082700),
    (-15.922240910, -40.492387100, -76.738638810),
    (-20.818571900, -27.442217500, -68.977583290),
    ( -8.993993112,  -7.230748101, -22.399036130),
    (  1.138888034,   5.785725498,   8.600822308),
    (  5.834142985,  18.709047480,  32.480679940),
    ( 11.470974520,  19.729631240,  43.875135630),
    (  9.874209286,   8.882877701,  26.928320210),
    (  3.100457733,   2.224834058,   7.101978254),
)

# Table C.1 (IBOF, Chung & Kwon): rows k = 0..20 (binomial in II, III), columns beta3, beta4, beta6.
IBOF_T = _table(
    ( 2.49409081657860E+01, -4.97217790110754E-01,  2.34146291570999E+01),
    (-4.35101153160329E+02,  2.34980797511405E+01, -4.12048043372534E+02),
    ( 7.03443657916476E+03,  1.53965820593506E+02,  5.73259594331015E+03),
    ( 3.72389335663877E+03, -3.91044251397838E+02,  3.19553200392089E+03),
    (-1.33931929894245E+05, -2.13755248785646E+03, -6.05006113515592E+04),
    ( 8.23995187366106E+05,  1.52772950743819E+05, -4.85212803064813E+04),
    (-1.59392396237307E+04,  2.96004865275814E+03, -1.10656935176569E+04),
    ( 8.80683515327916E+05, -4.00138947092812E+03, -4.77173740017567E+04),
    (-9.91630690741981E+06, -1.85949305922308E+06,  5.99066486689836E+06),
    ( 8.00970026849796E+06,  2.47717810054366E+06, -4.60543580680696E+07),
    ( 3.22219416256417E+04, -1.04092072189767E+04,  1.28967058686204E+04),
    (-2.37010458689252E+06,  1.01013983339062E+05,  2.03042960322874E+06),
    ( 3.79010599355267E+07,  7.32341494213578E+06, -5.56606156734835E+07),
    (-3.37010820273821E+07, -1.47919027644202E+07,  5.67424911007837E+08),
    (-2.57258805870567E+08, -6.35149929624336E+07, -1.52752854956514E+09),
    (-2.32153488525298E+04,  1.38088690964946E+04,  4.66767581292985E+03),
    ( 2.14419090344474E+06, -2.47435106210237E+05, -4.99321746092534E+06),
    (-4.49275591851490E+07, -9.02980378929272E+06,  1.32124828143333E+08),
    (-2.13133920223355E+07,  7.24969796807399E+06, -1.62359994620983E+09),
    ( 1.57076702372204E+09,  4.87093452892595E+08,  7.92526849882218E+09),
    (-3.95769398304473E+09, -1.60162178614234E+09, -1.28050778279459E+10),
)

# Verweyst's printed term order: [1, Λ1, Λ2, Λ1Λ2, Λ1², Λ2², Λ1²Λ2, Λ1Λ2², Λ1³, Λ2³, Λ1²Λ2²,
# Λ1³Λ2, Λ1Λ2³, Λ1⁴, Λ2⁴] (spec §5).
VST_TERMS = (
    (0, 0), (1, 0), (0, 1), (1, 1), (2, 0), (0, 2), (2, 1), (1, 2),
    (3, 0), (0, 3), (2, 2), (3, 1), (1, 3), (4, 0), (0, 4),
)  # fmt: skip

# [code] map pt: binomial row k (1-based) is printed VST row VST_BINOMIAL_ROWS[k - 1].
VST_BINOMIAL_ROWS = (1, 2, 3, 5, 4, 6, 9, 7, 8, 10, 14, 12, 11, 13, 15)


def _entry(numerator, terms, denominator=None, denominator_terms=None):
    """Bundle one orthotropic closure: ``(3, n)`` coefficients with their exponents."""
    return {
        "numerator": numerator,
        "terms": terms,
        "denominator": denominator,
        "denominator_terms": denominator_terms,
    }


#: Orthotropic (EBF) closures: name → numerator ``(3, n)`` and its exponents, and for rational
#: closures the denominator ``(3, m)`` and its exponents (spec §3 EBF, §5).
ORTHOTROPIC = {
    "EBF-LIN": _entry(EBF_LIN, binomial_terms(1)),
    "ORS": _entry(ORS, binomial_terms(1)),
    "EBF-QDR": _entry(EBF_QDR, binomial_terms(2)),
    "NAT1": _entry(NAT1, binomial_terms(2)),
    "ORF": _entry(ORF, binomial_terms(2)),
    "ORW": _entry(ORW, binomial_terms(2)),
    "NAT2": _entry(NAT2, binomial_terms(3)),
    "ORW3": _entry(ORW3_T.T, binomial_terms(3)),
    "WTZ": _entry(WTZ_NUM_T.T, binomial_terms(3), WTZ_DEN_T.T, binomial_terms(2)),
    "LAR32": _entry(LAR32_NUM_T.T, binomial_terms(3), LAR32_DEN_T.T, binomial_terms(2)),
    "VST": _entry(VST_T.T, VST_TERMS),
    "FFLAR4": _entry(FFLAR4_T.T, binomial_terms(4)),
    "LAR4": _entry(LAR4_T.T, binomial_terms(4)),
}
