/* router.h - which route a path is, which methods and whether a token it
 * needs, and the call of its handler: the table the HTTP glue (http.c)
 * and the request fuzzer (tests/fuzz/fuzz_http_request.c) share, with no
 * HTTP library in sight.
 */
#ifndef SRV_ROUTER_H
#define SRV_ROUTER_H
#include "routes.h"

/* The route of a path (without the query), and the {id} of a job route
 * copied into job_id (n bytes; "" otherwise). SRV_ROUTE_NONE: no route. */
srv_route srv_route_match(const char *path, char *job_id, size_t n);
/* The Allow header's value ("GET, HEAD, POST"); NULL for SRV_ROUTE_NONE. */
const char *srv_route_allowed_methods(srv_route r);
int srv_route_method_allowed(srv_route r, const char *method);
/* Whether a bearer token is needed (when the server has tokens). */
int srv_route_needs_token(srv_route r);
/* Call q->route's handler for q->method into r (a 404 for no route; a 500
 * if the handler left r empty). */
void srv_route_dispatch(srv_req *q, srv_resp *r);
#endif
