#pragma once
// What every fuzz target asserts of an answer, beyond "no crash": the
// promises the API makes to any client (api/README.md, docs/security.md).
// A broken promise is reported on stderr and aborts, so that libFuzzer
// keeps the input (and the replay driver fails on it).
#include <string>

#include "formation/api/http_types.hpp"

namespace formation::fuzz {

// Prints what was broken and aborts.
[[noreturn]] void finding(const std::string& what);

// An answer a client may get: a status in 100..599 that is not 500 (a 500
// is an input nobody validated), header names and values without CR, LF or
// NUL (no response splitting), and for every status from 400 a problem
// (RFC 9457): application/problem+json, a JSON object whose "status" is the
// response's and whose "type" and "title" are strings.
void check_response(const api::response& r);

// The problem the router would answer for the exception being handled
// (call inside a catch block), checked as above.
void check_current_problem();

}  // namespace formation::fuzz
