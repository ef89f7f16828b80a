# redocly.yaml - the rules `redocly lint` checks api/openapi.json with
# (tests/integration/test_gltf_clients.sh; Redocly CLI pinned in
# package-lock.json).
#
# recommended-strict turns every rule of Redocly's recommended set into an
# error (structure against the OpenAPI 3.1 schema, resolvable $refs, unique
# operationIds, a 2xx and a 4xx response per operation, licence, tag
# descriptions, unused components, ...). On top of that, rules the
# document is meant to satisfy and the recommended set leaves off: every
# operation and parameter described, every example valid against its
# schema, every 4xx answered with RFC 7807/9457 problem details, and only
# the media types the daemon really sends or accepts.
#
# Off, with the reason:
#   no-required-schema-properties-undefined: it reads the spec schema's
#     oneOf [{required: [vertex]}, {required: [point]}] (one of two members
#     of the enclosing object, a standard JSON Schema idiom) as requiring
#     undefined properties.
extends:
  - recommended-strict
rules:
  operation-description: error
  parameter-description: error
  operation-tag-defined: error
  no-invalid-media-type-examples: error
  no-invalid-schema-examples: error
  no-invalid-parameter-examples: error
  operation-4xx-problem-details-rfc7807: error
  no-unused-components: error
  component-name-unique: error
  array-parameter-serialization: error
  no-http-verbs-in-paths: error
  request-mime-type:
    severity: error
    allowedValues:
      - multipart/form-data
      - model/gltf-binary
      - model/gltf+json
      - model/obj
  response-mime-type:
    severity: error
    allowedValues:
      - application/json
      - application/problem+json
      - text/plain
      - image/svg+xml
      - model/gltf-binary
      - model/gltf+json
      - model/obj
  no-required-schema-properties-undefined: off
