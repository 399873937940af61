/* Included by _kernels.c (see there): placeholder. */

#define TTC_CORE_METHODS

static int ttc_core_module_init(PyObject *m) {
    (void)m;
    return 0;
}
