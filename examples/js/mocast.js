// Loads the mocast.v1 API from proto/ with @grpc/proto-loader and returns a
// MotionService client for `address` (insecure: a loopback or a trusted
// network; mocastd --tls for the rest).
const path = require('path');
const grpc = require('@grpc/grpc-js');
const protoLoader = require('@grpc/proto-loader');

const PROTO = path.join(__dirname, '..', '..', 'proto', 'mocast', 'v1',
                        'mocast.proto');

function client(address) {
  const definition = protoLoader.loadSync(PROTO, {
    keepCase: true, longs: Number, enums: String, defaults: true,
    oneofs: true,
  });
  const v1 = grpc.loadPackageDefinition(definition).mocast.v1;
  return new v1.MotionService(address, grpc.credentials.createInsecure());
}

// --name value pairs and --flag switches into an object.
function args(defaults) {
  const out = {...defaults};
  const argv = process.argv.slice(2);
  for (let i = 0; i < argv.length; ++i) {
    const key = argv[i].replace(/^--/, '').replace(/-/g, '_');
    if (typeof out[key] === 'boolean') out[key] = true;
    else out[key] = argv[++i];
  }
  return out;
}

module.exports = {client, args, grpc};
