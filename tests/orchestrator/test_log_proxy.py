"""The per-instance FMI 2.0 logger proxy: printf arguments substituted, each instance's messages
to its own logger (fmpy's proxy sends every FMU's messages to the last instance registered)."""
import ctypes

from fmpy.fmi2 import fmi2CallbackFunctions

from uavcosim.fmi import log_proxy


def _logger_of(messages):
    def on_text(instance, status, category, text):
        messages.append((instance.decode(), status, category.decode(), text.decode()))
    return on_text


def _call(callbacks, *args):
    """Call the installed logger as a C FMU does: componentEnvironment first, variadic after."""
    fn = ctypes.cast(callbacks.logger, ctypes.c_void_p).value
    variadic = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p,
                                *[ctypes.c_char_p if isinstance(a, bytes) else type(a) for a in args[4:]])(fn)
    variadic(callbacks.componentEnvironment, *args)


def test_the_proxy_compiles_with_the_system_compiler():
    assert log_proxy.library() is not None  # cc is a requirement of this project's CI


def test_printf_arguments_are_substituted():
    got = []
    cb = fmi2CallbackFunctions()
    keep = log_proxy.install(cb, _logger_of(got))
    _call(cb, b"ctrl", 3, b"logStatusError", b"step at t=%g failed: %s (code %d)", ctypes.c_double(2.5), b"x out of range", ctypes.c_int(7))
    assert got == [("ctrl", 3, "logStatusError", "step at t=2.5 failed: x out of range (code 7)")]
    del keep


def test_long_messages_are_not_truncated():
    got = []
    cb = fmi2CallbackFunctions()
    keep = log_proxy.install(cb, _logger_of(got))
    _call(cb, b"a", 1, b"c", b"%s|", b"y" * 5000)
    assert got[0][3] == "y" * 5000 + "|"
    del keep


def test_each_instance_reaches_its_own_logger_whatever_the_order():
    a, b = [], []
    cb_a, cb_b = fmi2CallbackFunctions(), fmi2CallbackFunctions()
    keep_a = log_proxy.install(cb_a, _logger_of(a))
    keep_b = log_proxy.install(cb_b, _logger_of(b))
    _call(cb_a, b"first", 1, b"w", b"from %s", b"A")
    _call(cb_b, b"second", 1, b"w", b"from %s", b"B")
    _call(cb_a, b"first", 1, b"w", b"again %s", b"A")
    assert [m[3] for m in a] == ["from A", "again A"]
    assert [m[3] for m in b] == ["from B"]
    del keep_a, keep_b
