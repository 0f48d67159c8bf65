// Not part of any firmware: the object that firmware_no_soft_float_check_detects_float feeds to
// the soft-float check, which must reject it on a core without an FPU (a float multiply and a
// double division become __aeabi_fmul and __aeabi_ddiv calls).
float ridgeline_canary_scale(float x, float y) { return x * y; }
double ridgeline_canary_ratio(double a, double b) { return a / b; }
