/* Included by _kernels.c (see there): placeholder. */

#define CONTACT_RESOLVE_METHODS

static int contact_resolve_module_init(PyObject *m) {
    (void)m;
    return 0;
}
