/* Private: forget the accessor macros of aia_sum_body.h (no include guard). */
#undef AIA_S
#undef AIA_S_LIVE
#undef AIA_S_T
#undef AIA_S_DT
#undef AIA_S_RK
#undef AIA_S_YK
#undef AIA_S_UK
#undef AIA_S_SAT
#undef AIA_S_C
#undef AIA_S_OUT
#undef AIA_S_NSAT
#undef AIA_S_RISE
#undef AIA_S_HDT
